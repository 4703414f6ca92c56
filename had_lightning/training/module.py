"""LightningModules: the HAN pair (HAD), a single HAN, AGRoL, AGRoL-MLP, AvatarPoser.

The networks are plain modules from ``models``; this file adds only losses, the
optimiser, and ``predictor(name)``: a callable sparse (B, N, 54) -> 6D (B, N, 132)
that the protocol's evaluation loop drives (the diffusion ones through ``diffusion``'s
composite sampler).

Why one run trains the HAN pair: HAD does not retrain anything (Sec. 3.4): it samples
two independently trained HANs. Training both in one LightningModule, on the same
batches, with one Adam over the union of their (disjoint) parameters is two independent
trainings: Adam is per-parameter, the summed loss has block-diagonal gradients, and
``train.optim.grad_clip`` clips each network's gradient norm on its own
(``clip_per_network``; False restores the old joint clip, which coupled the two). It
costs one data pipeline and gives the validation callback both networks at every epoch.
``method=han_sp`` etc. train one network.
"""

from __future__ import annotations

import zlib
from dataclasses import replace
from enum import Enum
from typing import Callable

import lightning as L
import torch
from torch import nn

from ..config import ExperimentConfig, Method, OptimizerKind, to_container
from ..diffusion import NoiseSchedule, PhasePlan, SamplerConfig, composite_sample
from ..geometry import MOTION_DIM, forward_kinematics, rot6d_to_matrix
from ..models import AGRoL, AGRoLMLP, AvatarPoser, HAN, HANOutput, HeadKind, upper_body_feature_mask
from .losses import avatarposer_loss, diffusion_loss, per_joint_l2

Predictor = Callable[[torch.Tensor], torch.Tensor]

#: Network names inside a module, used in metric names (val/han_sp/mpjpe, ...).
DIFFUSION_METHODS = (Method.had, Method.han_sp, Method.han_ap, Method.agrol)


def build_networks(cfg: ExperimentConfig) -> nn.ModuleDict:
    """The networks one ``fit`` of ``cfg.method`` trains, keyed by name."""
    frames = cfg.data.window  # the time-mixing convs fix N: the data's window rules
    han = replace(cfg.han, frames=frames)
    method = Method(cfg.method)
    if method is Method.had:
        return nn.ModuleDict({"han_sp": HAN(replace(han, head=HeadKind.sp)), "han_ap": HAN(replace(han, head=HeadKind.ap))})
    if method in (Method.han_sp, Method.han_ap):
        head = HeadKind.sp if method is Method.han_sp else HeadKind.ap
        return nn.ModuleDict({method.value: HAN(replace(han, head=head))})
    if method is Method.agrol:
        return nn.ModuleDict({"agrol": AGRoL(replace(cfg.agrol, frames=frames))})
    if method is Method.agrol_mlp:
        return nn.ModuleDict({"agrol_mlp": AGRoLMLP(replace(cfg.agrol, frames=frames))})
    return nn.ModuleDict({"avatarposer": AvatarPoser(cfg.avatarposer)})


def window_generators(sparse: torch.Tensor, seed: int) -> list[torch.Generator]:
    """One noise generator per window (B, N, 54), seeded by the seed and the window's own
    input: a window gets the same sample whatever batch, order or process it is in."""
    windows = sparse.detach().float().cpu().contiguous().numpy()
    return [torch.Generator().manual_seed(zlib.crc32(w.tobytes(), seed)) for w in windows]


class InferencePrecision(str, Enum):
    """What ``MotionModule.predictor`` runs the networks in."""

    fp32 = "fp32"
    # bf16 autocast: matmuls in bf16 (AMX); LayerNorm, the residual stream and the sampler in
    # fp32. A diffusion model's last step (t = 0, whose x0 estimate is the output) runs in
    # fp32: rounding the output to bf16 adds frame-to-frame noise that jitter, a third
    # difference x 60³, magnifies (+2.6 % jitter when every step is bf16, none this way).
    # 1.5-2x faster on batches of windows on this CPU, slower on one window (the casts
    # outweigh the matmuls); numbers in the README's "Speed" section.
    bf16 = "bf16"
    bf16_all = "bf16_all"  # bf16 at every step, the last too: what the fp32 last step buys


class MotionModule(L.LightningModule):
    """Trains ``cfg.method``'s networks; ``predictor`` gives what evaluation runs."""

    def __init__(
        self, config: dict, mean: torch.Tensor | None = None, std: torch.Tensor | None = None,
        offsets: torch.Tensor | None = None,
    ) -> None:
        """config: a plain ExperimentConfig dict. mean/std (132,): target normalisation;
        offsets (22, 3): the skeleton. All three are buffers, so a checkpoint restores them."""
        super().__init__()
        mean = torch.zeros(MOTION_DIM) if mean is None else mean
        std = torch.ones(MOTION_DIM) if std is None else std
        offsets = torch.zeros(22, 3) if offsets is None else offsets
        from ..config import from_container

        self.cfg: ExperimentConfig = from_container(config)
        # Plain containers only, so weights_only checkpoint loading accepts them.
        self.save_hyperparameters({"config": to_container(self.cfg)})
        self.method = Method(self.cfg.method)
        self.networks = build_networks(self.cfg)
        self.schedule = NoiseSchedule.from_config(self.cfg.schedule)
        self.register_buffer("mean", mean.float().clone())  # (132,) target normalisation
        self.register_buffer("std", std.float().clone())
        self.register_buffer("offsets", offsets.float().clone())  # (22, 3) canonical skeleton
        self.register_buffer("upper_mask", upper_body_feature_mask())

    # ---- training -------------------------------------------------------------------
    @property
    def is_diffusion(self) -> bool:
        return self.method in DIFFUSION_METHODS

    def _step_and_noise(self, seeds: torch.Tensor, shape: torch.Size) -> tuple[torch.Tensor, torch.Tensor]:
        """Diffusion step t (B,) and noise (B, N, 132), each sample's from its own seed.

        Drawn per sample (not per batch) so that a resumed run, or the same samples
        split over several processes, trains on exactly the same noisy inputs.
        """
        steps, noises = [], []
        for seed in seeds.tolist():
            gen = torch.Generator().manual_seed(int(seed))
            steps.append(torch.randint(0, self.schedule.num_steps, (1,), generator=gen))
            noises.append(torch.randn(shape[1:], generator=gen))
        return torch.cat(steps).to(self.device), torch.stack(noises).to(self.device)

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        losses = self._diffusion_losses(batch) if self.is_diffusion else self._regression_losses(batch)
        total = torch.stack(list(losses.values())).sum()
        for name, value in losses.items():
            self.log(f"train/{name}", value, on_step=True, on_epoch=True, batch_size=batch["sparse"].shape[0])
        self.log("train/loss", total, prog_bar=True, on_step=True, on_epoch=True, batch_size=batch["sparse"].shape[0])
        return total

    def _diffusion_losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        x0 = (batch["motion"] - self.mean) / self.std  # (B, N, 132) normalised target
        cond = batch["sparse"]
        t, noise = self._step_and_noise(batch["noise_seed"], x0.shape)
        x_t = self.schedule.q_sample(x0, t, noise)
        losses, kind = {}, self.cfg.train.loss
        for name, net in self.networks.items():
            out = self._training_call(name)(x_t, t, cond)
            if isinstance(net, HAN):
                losses[f"{name}/final"] = diffusion_loss(kind, out.final, x0)  # Eq. (3)
                if self.cfg.train.intermediate_supervision and net.config.hmr:
                    losses[f"{name}/coarse"] = diffusion_loss(kind, out.coarse, x0)  # IS, Eq. (16)
            else:
                losses[name] = diffusion_loss(kind, out, x0)
        return losses

    def _training_call(self, name: str) -> Callable:
        """``networks[name]`` as training calls it: eager, or with ``train.compile`` its
        ``torch.compile``d twin (made once; a plain dict, so not a submodule: the state_dict
        and checkpoints stay those of the eager networks, and evaluation stays eager)."""
        net = self.networks[name]
        if not self.cfg.train.compile:
            return net
        compiled = self.__dict__.setdefault("_compiled_for_training", {})
        if name not in compiled:
            compiled[name] = torch.compile(net, dynamic=False)
        return compiled[name]

    def _regression_losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        (name, _), = self.networks.items()
        net = self._training_call(name)
        if self.method is Method.agrol_mlp:
            pred = net(batch["sparse"])  # (B, N, 132), real 6D (no normalisation: AGRoL-MLP, AvatarPoser)
            return {name: per_joint_l2(pred, batch["motion"])}
        k = min(self.cfg.avatarposer.train_frames, batch["sparse"].shape[1])
        pred = net(batch["sparse"], last=k)  # (B, K, 132): the crop's newest K frames
        motion, gt_positions = batch["motion"][:, -k:], batch["positions"][:, -k:]
        return {name: avatarposer_loss(pred, motion, self._positions(pred, gt_positions), gt_positions)}

    def _positions(self, rot6d: torch.Tensor, gt_positions: torch.Tensor) -> torch.Tensor:
        """FK of predicted 6D (B, N, 132) through the skeleton, root placed at the true root."""
        rot = rot6d_to_matrix(rot6d.float().unflatten(-1, (-1, 6)))
        return forward_kinematics(rot, self.offsets, gt_positions[..., 0, :].float()).positions

    def on_train_epoch_start(self) -> None:
        # Crops are drawn from (seed, epoch, index): tell the dataset which epoch this is.
        datamodule = getattr(self.trainer, "datamodule", None)
        if datamodule is not None and getattr(datamodule, "train_set", None) is not None:
            datamodule.train_set.set_epoch(self.current_epoch)

    def configure_gradient_clipping(self, optimizer, gradient_clip_val=None, gradient_clip_algorithm=None) -> None:
        """Clip by norm per network (``clip_per_network``), else Lightning's joint clip."""
        if not gradient_clip_val or not self.cfg.train.optim.clip_per_network:
            return super().configure_gradient_clipping(optimizer, gradient_clip_val, gradient_clip_algorithm)
        for net in self.networks.values():
            torch.nn.utils.clip_grad_norm_(net.parameters(), gradient_clip_val)

    def configure_optimizers(self):
        o = self.cfg.train.optim
        cls = torch.optim.AdamW if o.optimizer is OptimizerKind.adamw else torch.optim.Adam
        optimizer = cls(self.parameters(), lr=o.lr, weight_decay=o.weight_decay)
        if not o.decay_every:
            return optimizer
        scheduler = torch.optim.lr_scheduler.StepLR(optimizer, step_size=o.decay_every, gamma=o.decay_factor)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}

    # ---- inference --------------------------------------------------------------------
    def method_names(self, ablations: bool = True) -> list[str]:
        """Every method this module can be evaluated as: HAD and each network alone, and
        with ``ablations`` the sampler's PMR-only and AMR-only plans (Table 3)."""
        if self.method is Method.had:
            return ["had", "han_sp", "han_ap"] + (["pmr_only", "amr_only"] if ablations else [])
        return list(self.networks.keys())

    def predictor(self, name: str, sampler: SamplerConfig | None = None, seed: int | None = None, *,
                  precision: InferencePrecision | str = InferencePrecision.fp32, compiled: bool = False) -> Predictor:
        """sparse (B, N, 54) -> real 6D (B, N, 132) for method ``name`` (see method_names).

        Runs under ``torch.inference_mode``. ``precision=bf16`` runs the networks under bf16
        autocast, but for a diffusion model's last step (see InferencePrecision); the
        sampler's posterior math stays fp32. ``compiled`` runs them through ``torch.compile``
        (compiled once per module and network, and once more per new batch size). Both are
        opt-in: the default gives the fp32 numbers every table is computed with.
        """
        sampler = sampler or self.cfg.sampler
        seed = self.cfg.eval.seed if seed is None else seed
        precision = InferencePrecision(precision)
        bf16 = precision is not InferencePrecision.fp32
        net = lambda key: _inference_network(self, key, compiled)  # noqa: E731
        if not self.is_diffusion:
            regress = net(name)

            def predict_direct(sparse: torch.Tensor) -> torch.Tensor:
                with torch.inference_mode(), torch.autocast(sparse.device.type, torch.bfloat16, enabled=bf16):
                    out = regress(sparse.to(self.device)).float()  # (B, N, 132)
                return out.clone()  # a normal tensor, usable outside inference mode

            return predict_direct

        keys, sampler = self.sampling_plan(name, sampler)
        last_t = int(self.schedule.respace(sampler.steps).timesteps[0])  # the step that returns its x0
        last_t = -1 if precision is InferencePrecision.bf16_all else last_t
        denoisers = {k: _x0_denoiser(net(v), bf16, last_t, self.networks[v]) for k, v in keys.items()}

        def predict(sparse: torch.Tensor) -> torch.Tensor:
            with torch.inference_mode():
                sparse = sparse.to(self.device)
                x0 = composite_sample(denoisers, sparse, self.schedule, sampler, window_generators(sparse, seed),
                                      motion_dim=MOTION_DIM, upper_mask=self.upper_mask)
            return x0 * self.std + self.mean  # outside inference mode: a normal tensor

        return predict

    def sampling_plan(self, name: str, sampler: SamplerConfig | None = None) -> tuple[dict[str, str], SamplerConfig]:
        """What the sampler runs for diffusion method ``name``: {sampler denoiser name:
        network key} and the sampler settings (HAD's plans use both HANs; a network alone
        is the single plan, AGRoL with its own 5 test-time steps, protocol.md)."""
        sampler = sampler or self.cfg.sampler
        plans = {"had": PhasePlan.had, "pmr_only": PhasePlan.pmr_only, "amr_only": PhasePlan.amr_only}
        if name in plans:
            return {"ap": "han_ap", "sp": "han_sp"}, replace(sampler, phases=plans[name])
        steps = 5 if name == "agrol" else sampler.steps
        return {name: name}, replace(sampler, phases=PhasePlan.single, steps=steps)


def _x0_denoiser(net: Callable, bf16: bool = False, last_t: int = 0, last_net: Callable | None = None):
    """A network as the sampler's denoiser: its x0 estimate (HAN's final) in fp32. With
    ``bf16``, under bf16 autocast at every step but the one at ``last_t`` (InferencePrecision),
    which runs ``last_net`` (the eager network when ``net`` is compiled: one fp32 step does
    not pay for a second compile)."""
    def call(x_t, t, cond):
        last = bf16 and int(t[0]) == last_t
        with torch.autocast(x_t.device.type, torch.bfloat16, enabled=bf16 and not last):
            out = (last_net if last and last_net is not None else net)(x_t, t, cond)
        out = out.final if isinstance(out, HANOutput) else out
        return out.float()
    return call


def _inference_network(module: MotionModule, name: str, compiled: bool) -> Callable:
    """``module.networks[name]``, or its ``torch.compile``d twin, made once per module."""
    net = module.networks[name]
    if not compiled:
        return net
    cache = module.__dict__.setdefault("_compiled_networks", {})  # a plain dict: not registered as submodules
    if name not in cache:
        cache[name] = torch.compile(net, dynamic=False)
    return cache[name]
