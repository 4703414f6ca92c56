"""LightningModules: the HAN pair (HAD), a single HAN, AGRoL, AGRoL-MLP, AvatarPoser.

The networks are plain modules from ``models`` (built by ``inference.build_networks``); this
file adds only losses and the optimiser. ``predictor(name)`` and ``method_names()`` hand
over to ``inference`` (``inference.predictor(module, name)``): a callable sparse (B, N, 54)
-> 6D (B, N, 132) that the protocol's evaluation loop drives.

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

from typing import Callable

import lightning as L
import torch

from ..config import ExperimentConfig, Method, OptimizerKind, to_container
from ..diffusion import NoiseSchedule, SamplerConfig
from ..geometry import MOTION_DIM, Joint, forward_kinematics, rot6d_to_matrix
from .. import inference
from ..inference import Predictor, build_networks
from ..models import HAN, upper_body_feature_mask
from ..evaluation.loop import head_aligned_positions
from ..models.losses import avatarposer_loss, diffusion_loss, per_joint_l2, position_losses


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
        return inference.is_diffusion(self)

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
                final = out.final
            else:
                losses[name] = diffusion_loss(kind, out, x0)
                final = out
            losses.update(self._position_terms(name, final, batch, normalised=True))
        return losses

    def _position_terms(self, name: str, pred: torch.Tensor, batch: dict[str, torch.Tensor],
                        normalised: bool = False) -> dict[str, torch.Tensor]:
        """``train.position_loss``'s terms for a predicted 6D (B, N, 132), real or (``normalised``)
        in the diffusion networks' space: FK through the crop's skeleton, head on the true head
        (as evaluation places it), in fp32."""
        cfg = self.cfg.train.position_loss
        if not cfg.enabled:
            return {}
        rot6d = pred * self.std + self.mean if normalised else pred
        gt = batch["positions"].float()  # (B, N, 22, 3)
        # An augmented crop (data.augment.scale) brings its own body: (B, 22, 3).
        offsets = batch["offsets"][:, None].float() if "offsets" in batch else self.offsets
        posed_terms = self._compiled("position terms", _posed_terms)  # FK's 22 small steps, fused
        with torch.autocast(self.device.type, enabled=False):
            return {f"{name}/{term}": value for term, value in posed_terms(cfg, rot6d.float(), offsets, gt).items()}

    def _training_call(self, name: str) -> Callable:
        """``networks[name]`` as training calls it (:meth:`_compiled`; evaluation stays eager)."""
        return self._compiled(name, self.networks[name])

    def _compiled(self, key: str, fn: Callable) -> Callable:
        """``fn`` itself, or with ``train.compile`` its ``torch.compile``d twin, made once per
        ``key`` (a plain dict, so not a submodule: the state_dict and checkpoints stay those of
        the eager networks)."""
        if not self.cfg.train.compile:
            return fn
        compiled = self.__dict__.setdefault("_compiled_for_training", {})
        if key not in compiled:
            compiled[key] = torch.compile(fn, dynamic=False)
        return compiled[key]

    def _regression_losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        (name, _), = self.networks.items()
        net = self._training_call(name)
        if self.method is Method.agrol_mlp:
            pred = net(batch["sparse"])  # (B, N, 132), real 6D (no normalisation: AGRoL-MLP, AvatarPoser)
            return {name: per_joint_l2(pred, batch["motion"]), **self._position_terms(name, pred, batch)}
        k = min(self.cfg.avatarposer.train_frames, batch["sparse"].shape[1])
        pred = net(batch["sparse"], last=k)  # (B, K, 132): the crop's newest K frames
        motion, gt_positions = batch["motion"][:, -k:], batch["positions"][:, -k:]
        # An augmented crop (data.augment.scale) brings its own body: (B, 22, 3).
        offsets = batch["offsets"][:, None] if "offsets" in batch else self.offsets
        return {name: avatarposer_loss(pred, motion, self._positions(pred, gt_positions, offsets), gt_positions)}

    def _positions(self, rot6d: torch.Tensor, gt_positions: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
        """FK of predicted 6D (B, N, 132) through ``offsets`` (22, 3) or (B, 1, 22, 3), root
        placed at the true root."""
        rot = rot6d_to_matrix(rot6d.float().unflatten(-1, (-1, 6)))
        return forward_kinematics(rot, offsets.float(), gt_positions[..., 0, :].float()).positions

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

    # ---- inference: ``inference`` owns it; these two hand over -------------------------
    def method_names(self, ablations: bool = True) -> list[str]:
        """``inference.method_names(self, ablations)``: every method this module can be evaluated as."""
        return inference.method_names(self, ablations)

    def predictor(self, name: str, sampler: SamplerConfig | None = None, seed: int | None = None, **options) -> Predictor:
        """``inference.predictor(self, name, sampler, seed, **options)``: sparse (B, N, 54) -> real 6D (B, N, 132)."""
        return inference.predictor(self, name, sampler, seed, **options)


def _posed_terms(cfg, rot6d: torch.Tensor, offsets: torch.Tensor, gt: torch.Tensor) -> dict[str, torch.Tensor]:
    """``position_losses`` of real 6D (B, N, 132) posed through ``offsets`` with the head on
    the true head ``gt[..., head, :]`` (gt: (B, N, 22, 3)), as evaluation poses it."""
    pred = head_aligned_positions(rot6d.unflatten(-1, (-1, 6)), offsets, gt[..., Joint.head, :])
    return position_losses(cfg, pred, gt)
