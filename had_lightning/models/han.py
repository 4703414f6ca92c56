"""Human Anatomy Network (HAN), Sec. 3.2 and Fig. 2 of the HAD paper.

    x_t, c, t --LSM--> f_L --IFE (Eq. 4)--> f_I --TFP (Eq. 5)--> f_T
    head SP: x̂ <- f_T          head AP: x̂_upper <- f_I, x̂_lower <- f_T      (Fig. 2b)
    x̂ (coarse) --HMR (Eqs. 6-11)--> x (final)

Both outputs are x0 estimates (the paper predicts the clean motion, Sec. 3.1); the loss
supervises both (Eq. 16). Each component is one submodule below, named as in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import torch
from torch import Tensor, nn
from torch.nn import functional as F

from ..geometry.skeleton import (
    ARMS,
    LEGS,
    LOWER_BODY,
    MOTION_DIM,
    ROT6D_DIM,
    SPARSE_DIM,
    TORSO,
    UPPER_BODY,
    joint_feature_index,
)
from .blocks import BasicBlock, TimestepEmbedder, time_matmul
from .input_frame import InputFrame, network_input


class HeadKind(str, Enum):
    sp = "sp"  # Smooth Prediction: everything from f_T
    ap = "ap"  # Accurate Prediction: upper body from f_I, lower body from f_T


class TFPUpsample(str, Enum):
    """How TFP brings a scale's ceil(N/s) frames back to N (the paper: "MLP", Eq. 5)."""

    time_mlp = "time_mlp"  # a learned dense map over time: Linear(N/s -> N), SiLU, Linear(N -> N)
    # Linear interpolation over time (smooth by construction), then a per-frame MLP over
    # the features: Linear(D -> D), SiLU, Linear(D -> D).
    interp_mlp = "interp_mlp"


class HMRPartition(str, Enum):
    """The body parts HMR encodes apart (Eqs. 6-11)."""

    torso_arms_legs = "torso_arms_legs"  # the paper: torso < arms < legs
    none = "none"  # one part, the whole body: HMR without the hierarchy (the partition's ablation)


def upper_body_feature_mask(motion_dim: int = MOTION_DIM) -> Tensor:
    """(132,) bool, True on the 6D features of UPPER_BODY: the mask HAD's PMR step takes from AP."""
    mask = torch.zeros(motion_dim, dtype=torch.bool)
    mask[joint_feature_index(UPPER_BODY)] = True
    return mask


def _inverse_joint_order(parts: list[tuple[int, ...]]) -> Tensor:
    """(22,) permutation of joints that puts cat(parts) back in joint order (see _select_joints)."""
    order = torch.tensor([j for part in parts for j in part])
    return torch.argsort(order)


def _select_joints(x: Tensor, joints: Tensor) -> Tensor:
    """x: (..., J*6) -> (..., len(joints)*6), the 6D features of ``joints`` in that order.

    One index_select over the joint axis moves whole 6D blocks: ~3x faster on CPU than
    indexing the 132 features one by one, for the same result.
    """
    return torch.index_select(x.unflatten(-1, (-1, ROT6D_DIM)), -2, joints).flatten(-2)


class _JointPermutation(torch.autograd.Function):
    """x (..., J*6) -> the same features with whole joints in ``order`` (a permutation of all
    J); its backward is the inverse permutation, again one index_select. (index_select's own
    backward is an index_add into zeros: ~6 % of a CPU training step, for a map that moves
    values and adds nothing.) Values and gradients equal ``_select_joints``' exactly."""

    @staticmethod
    def forward(ctx, x: Tensor, order: Tensor, inverse: Tensor) -> Tensor:
        ctx.save_for_backward(inverse)
        return _select_joints(x, order)

    @staticmethod
    def backward(ctx, grad: Tensor):
        (inverse,) = ctx.saved_tensors
        return _select_joints(grad, inverse), None, None


def permute_joints(x: Tensor, order: Tensor, inverse: Tensor) -> Tensor:
    """(..., J*6) -> (..., J*6) with joints in ``order``; ``inverse`` = argsort(order)."""
    if torch.compiler.is_compiling() or not (torch.is_grad_enabled() and x.requires_grad):
        # Under torch.compile the custom backward would split the graph (measured: 8 % slower
        # than inductor's own index_select backward); without autograd there is no backward.
        return _select_joints(x, order)
    return _JointPermutation.apply(x, order, inverse)


@dataclass
class HANConfig:
    motion_dim: int = MOTION_DIM  # K = 22 joints x 6D (protocol output)
    sparse_dim: int = SPARSE_DIM  # C = 3 trackers x 18 (protocol input)
    frames: int = 196  # N, the paper's window (Sec. 4.3); the time-mixing convs fix it
    latent_dim: int = 512  # D. Not given in the paper: AGRoL's width, so the two compare block for block
    # --- Table 2's switches. A disabled component has no parameters and becomes the identity:
    ife: bool = True  # off: f_I = f_L
    tfp: bool = True  # off: f_T = f_I (so the AP head reads f_I for both halves, i.e. acts as SP)
    hmr: bool = True  # off: final = coarse
    head: HeadKind = HeadKind.sp  # HAN-SP (m_s) or HAN-AP (m_a), Sec. 3.3
    # Not given in the paper: M. 4 residual blocks. With LSM's block, 3 TFP blocks on
    # shorter timelines and 3 half-width HMR blocks HAN has 11 blocks, near AGRoL's 12,
    # but one pass is 0.90 of AGRoL's FLOPs (1.78 vs 1.98 GFLOP per 196-frame window,
    # interp_mlp TFP). Kept modest on purpose: HAD calls a HAN 2*Rp+Ra = 10 times per
    # window at R=8, 6 times at R=5, against AGRoL's 5 calls. Eq. (4)'s skip is the
    # block's own residual path (see IterativeFeatureEnhancement).
    # Depth against AGRoL, compared at about equal parameters (issue 13): at the CPU sizes
    # (config.cpu_han: D = 192, M = 2, HMR 96; cpu_agrol: 6 blocks of 256) one HAN has 1.20 M
    # parameters and 0.287 GFLOP per 196-frame window, AGRoL 1.24 M and 0.356 GFLOP: 0.97x the
    # parameters, 0.80x the FLOPs (bench/tools/flops.count_flops, interp_mlp TFP; time_mlp: 1.13 M).
    ife_blocks: int = 4
    # Not given in the paper: S. Only coarser timelines (N/2, N/4, N/8 = 98, 49, 25 frames
    # at N=196): TFP is there to smooth (Table 2: jitter 8.62 -> 5.88), a scale of 1 would
    # add a full-rate path. N not divisible by s: average pooling with ceil, the last
    # window averaging only the frames that exist (F.avg_pool1d(ceil_mode=True)).
    tfp_scales: tuple[int, ...] = (2, 4, 8)
    # Not given in the paper: the width of the three HMR encoders. A part carries at most
    # 8 joints x 6 = 48 numbers, so half of D is ample and each HMR block costs ~1/4 of a
    # full one.
    hmr_dim: int = 256
    # Not given in the paper: HMR predicts a correction added to the coarse x̂ (final =
    # coarse + HMR(coarse)), not the motion from scratch: HMR "refines" (Sec. 3.2) and the
    # coarse x̂ is already supervised (Eq. 16), so HMR starts near a good answer. False:
    # Eqs. (6)-(11) as written; measured within a seed of the residual (15.13 against 15.25
    # val MPJPE at 512 steps, RESULTS.md), so the default stays.
    hmr_residual: bool = True
    # Where c's positions are seen from (input_frame.py): the room (the protocol's row) or
    # the floor around the head. Not in the paper.
    input_frame: InputFrame = InputFrame.world
    # The parts HMR refines apart: the paper's torso/arms/legs, or the whole body as one
    # part (to measure what the hierarchy itself buys).
    hmr_partition: HMRPartition = HMRPartition.torso_arms_legs
    # TFP's way back to N frames (see TFPUpsample). time_mlp: the learned dense map over
    # time this project started with; interp_mlp: a fixed linear upsampling then a
    # per-frame MLP, the other reading of the paper's "MLP". Measured (RESULTS.md "Fidelity
    # switches", 512 steps, val, 2 seeds): interp_mlp makes HAN-SP's coarse output as smooth
    # as the truth (|Δ³|/|Δ¹| 0.995 against 2.78, truth 1.02), halves HAD's jitter (37.7 ->
    # 20.6, mean of seeds 0 and 1) at a lower MPJPE (15.15 -> 14.98), and makes SP the smooth
    # one (22.9 against AP's 30.0), as in the paper. Hence the default. Runs stored without
    # this key were time_mlp (config.FORMER_DEFAULTS): the shipped runs load as trained.
    tfp_upsample: TFPUpsample = TFPUpsample.interp_mlp
    # Sinusoid only, like AGRoL (see blocks.TimestepEmbedder); True adds MDM's MLP.
    time_mlp: bool = False
    # Dropout on the two branches of every block of LSM, IFE, TFP and HMR (blocks.BasicBlock).
    # Not in the paper (0: none); issue 22 §3's regulariser for new motion.
    dropout: float = 0.0


def table2_variants() -> dict[str, dict]:
    """Table 2's rows as HANConfig overrides. The "w/o IS" rows are the HAN rows trained
    without L_coarse (Eq. 16): a loss setting, not a network one."""
    return {
        "lsm": dict(ife=False, tfp=False, hmr=False, head=HeadKind.sp),
        "lsm_ife": dict(ife=True, tfp=False, hmr=False, head=HeadKind.sp),
        "lsm_tfp": dict(ife=False, tfp=True, hmr=False, head=HeadKind.sp),
        "lsm_ife_tfp_sp": dict(ife=True, tfp=True, hmr=False, head=HeadKind.sp),
        "lsm_ife_tfp_ap": dict(ife=True, tfp=True, hmr=False, head=HeadKind.ap),
        "han_sp": dict(ife=True, tfp=True, hmr=True, head=HeadKind.sp),
        "han_ap": dict(ife=True, tfp=True, hmr=True, head=HeadKind.ap),
    }


@dataclass
class HANOutput:
    coarse: Tensor  # (B, N, K) x̂ of the SP/AP head, supervised by L_coarse (Eq. 16)
    final: Tensor  # (B, N, K) after HMR (= coarse when HMR is off), the x0 estimate


class LatentSpaceMapping(nn.Module):
    """LSM: f_x = FC(x_t), f_c = FC(c), f_L = BasicBlock([f_x, f_c], f_t): (B, N, D).

    The paper concatenates f_t too; a Linear of a concatenation is a sum of Linears, so
    adding f_t's projection inside the block (AGRoL's way, after a SiLU) is that map.
    """

    def __init__(self, cfg: HANConfig):
        super().__init__()
        d = cfg.latent_dim
        self.input_frame = InputFrame(cfg.input_frame)
        self.motion_in = nn.Linear(cfg.motion_dim, d)
        self.sparse_in = nn.Linear(cfg.sparse_dim, d)
        self.block = BasicBlock(d, cfg.frames, in_dim=2 * d, emb_dim=d, dropout=cfg.dropout)

    def forward(self, x_t: Tensor, cond: Tensor, emb: Tensor) -> Tensor:
        cond = network_input(cond, self.input_frame)  # input_frame.py: c as this network sees it
        f = torch.cat([self.motion_in(x_t), self.sparse_in(cond)], dim=-1)  # (B, N, 2D)
        return self.block(f, emb)  # (B, N, D)


class IterativeFeatureEnhancement(nn.Module):
    """IFE, Eq. (4): f_I^j = f_I^{j-1} + Block(f_I^{j-1}), j = 1..M, f_I^0 = f_L.

    Eq. (4)'s skip is the BasicBlock's own residual path (it returns its input plus its
    two branches); adding a second skip outside would double the stream each iteration.
    """

    def __init__(self, cfg: HANConfig):
        super().__init__()
        d = cfg.latent_dim
        self.blocks = nn.ModuleList(BasicBlock(d, cfg.frames, emb_dim=d, dropout=cfg.dropout)
                                    for _ in range(cfg.ife_blocks))

    def forward(self, f: Tensor, emb: Tensor) -> Tensor:
        for block in self.blocks:
            f = block(f, emb)  # (B, N, D)
        return f


class TemporalFeaturePyramid(nn.Module):
    """TFP, Eq. (5): f_T = (1/L) sum_i Up_i(Block_i(Down_{s_i}(f_I))), all (B, N, D).

    Down: average pooling over time by s (ceil, so N/s rounds up). Up (``tfp_upsample``):
    either an MLP over the time axis, ceil(N/s) -> N -> N frames (Linear, SiLU, Linear),
    shared by all features (``time_mlp``), or linear interpolation to N frames followed by
    a per-frame MLP over the features, D -> D -> D (``interp_mlp``). Not given in the
    paper: the pooling and the MLP's shape (it says "downsampled" and "MLP").
    """

    def __init__(self, cfg: HANConfig):
        super().__init__()
        d, n = cfg.latent_dim, cfg.frames
        self.frames = n
        self.scales = tuple(cfg.tfp_scales)
        self.mode = TFPUpsample(cfg.tfp_upsample)
        lengths = [math.ceil(n / s) for s in self.scales]
        self.blocks = nn.ModuleList(BasicBlock(d, m, emb_dim=d, dropout=cfg.dropout) for m in lengths)
        if self.mode is TFPUpsample.time_mlp:
            layers = [(m, n, n) for m in lengths]  # over time
        else:
            layers = [(d, d, d) for _ in lengths]  # over features, after interpolation
        self.upsample = nn.ModuleList(
            nn.Sequential(nn.Linear(a, b), nn.SiLU(), nn.Linear(b, c)) for a, b, c in layers
        )
        if self.mode is TFPUpsample.interp_mlp:  # Up's fixed interpolation, (N, ceil(N/s)) per scale
            for m in lengths:
                self.register_buffer(f"interp_{m}", interpolation_matrix(m, n), persistent=False)

    def forward(self, f: Tensor, emb: Tensor) -> Tensor:
        total = None
        for s, block, up in zip(self.scales, self.blocks, self.upsample):
            low = F.avg_pool1d(f.transpose(1, 2), s, s, ceil_mode=True)  # (B, D, ceil(N/s))
            low = block(low.transpose(1, 2), emb)  # (B, ceil(N/s), D)
            high = self._up(up, low)  # (B, N, D)
            total = high if total is None else total + high
        return total / len(self.scales)  # Eq. (5)

    def _up(self, mlp: nn.Sequential, low: Tensor) -> Tensor:
        """(B, ceil(N/s), D) -> (B, N, D), by ``self.mode``."""
        if self.mode is TFPUpsample.time_mlp:
            return _time_mlp(mlp, low)
        # mlp(interpolate(low)), computed as (SiLU, Linear) of interpolate(Linear(low)): the
        # interpolation is over time and each row of its matrix sums to 1, so it commutes with
        # the first per-frame Linear (bias included), which then runs on ceil(N/s) frames, not
        # N. The interpolation is a (N, M) matmul in fp32 (its weights, multiples of M/N, are
        # not bf16 numbers), equal to F.interpolate(mode="linear") to float rounding.
        first, act, second = mlp
        h = first(low)  # (B, M, D)
        matrix = getattr(self, f"interp_{low.shape[1]}")  # (N, M)
        with torch.autocast(h.device.type, enabled=False):
            high = torch.bmm(matrix.float().expand(h.shape[0], -1, -1), h.float()).to(h.dtype)  # (B, N, D), in h's dtype
        return second(act(high))  # (B, N, D)


def interpolation_matrix(m: int, n: int) -> Tensor:
    """(n, m): W @ x (x: m frames) is ``F.interpolate(x, size=n, mode="linear",
    align_corners=False)`` over time (rows sum to 1)."""
    return F.interpolate(torch.eye(m)[None], size=n, mode="linear", align_corners=False)[0].T.contiguous()


def _time_mlp(mlp: nn.Sequential, x: Tensor) -> Tensor:
    """``mlp`` (Linear, act, Linear) over the time axis: (B, M, D) -> (B, N, D).

    The same map as ``mlp(x.transpose(1, 2)).transpose(1, 2)``, computed as W @ x so that
    no (B, D, M) copy is made (the Linear would copy the transposed input).
    """
    first, act, second = mlp
    h = act(time_matmul(first.weight, first.bias, x))  # (B, N, D)
    return time_matmul(second.weight, second.bias, h)  # (B, N, D)


class PredictionHead(nn.Module):
    """Coarse x̂: SP reads f_T for all K features; AP reads f_I for UPPER_BODY's and f_T
    for LOWER_BODY's (Fig. 2b), merged back into joint order."""

    def __init__(self, cfg: HANConfig):
        super().__init__()
        d = cfg.latent_dim
        self.kind = HeadKind(cfg.head)
        if self.kind is HeadKind.sp:
            self.smooth = nn.Linear(d, cfg.motion_dim)
        else:
            upper, lower = joint_feature_index(UPPER_BODY), joint_feature_index(LOWER_BODY)
            self.upper = nn.Linear(d, len(upper))
            self.lower = nn.Linear(d, len(lower))
            self.register_buffer("order", torch.tensor(UPPER_BODY + LOWER_BODY), persistent=False)
            self.register_buffer("inverse", _inverse_joint_order([UPPER_BODY, LOWER_BODY]), persistent=False)

    def forward(self, f_i: Tensor, f_t: Tensor) -> Tensor:
        if self.kind is HeadKind.sp:
            return self.smooth(f_t)  # (B, N, K)
        parts = torch.cat([self.upper(f_i), self.lower(f_t)], dim=-1)  # (B, N, 78 + 54)
        return permute_joints(parts, self.inverse, self.order)  # (B, N, K) in joint order


class PartEncoder(nn.Module):
    """Eqs. (6)-(8): Linear -> BasicBlock -> Linear. (B, N, K_part) -> (B, N, hmr_dim)."""

    def __init__(self, in_dim: int, cfg: HANConfig):
        super().__init__()
        h = cfg.hmr_dim
        self.inp = nn.Linear(in_dim, h)
        self.block = BasicBlock(h, cfg.frames, emb_dim=cfg.latent_dim, dropout=cfg.dropout)
        self.out = nn.Linear(h, h)

    def forward(self, x: Tensor, emb: Tensor) -> Tensor:
        return self.out(self.block(self.inp(x), emb))


class HierarchicalMotionRefinement(nn.Module):
    """HMR, Eqs. (6)-(11): encode torso, arms, legs of x̂ apart; decode each part from its
    own features and those of the parts nearer the root (torso < arms < legs).

    ``hmr_partition=none`` refines the whole body as one part (one encoder, one decoder):
    the partition's ablation. ``hmr_residual``: final = coarse + HMR(coarse), else the
    equations as written, final = HMR(coarse).
    """

    def __init__(self, cfg: HANConfig):
        super().__init__()
        h = cfg.hmr_dim
        self.residual = cfg.hmr_residual
        if HMRPartition(cfg.hmr_partition) is HMRPartition.torso_arms_legs:
            named = {"torso": TORSO, "arms": ARMS, "legs": LEGS}  # root first: Eqs. (6)-(8)
        else:
            named = {"body": tuple(range(len(TORSO) + len(ARMS) + len(LEGS)))}
        self.parts = tuple(named)
        # The parts' joints back to back (torso, arms, legs): one permutation, then slices.
        self.register_buffer("order", torch.tensor([j for joints in named.values() for j in joints]), persistent=False)
        self.register_buffer("inverse", _inverse_joint_order(list(named.values())), persistent=False)
        sizes = {name: len(joint_feature_index(joints)) for name, joints in named.items()}
        self.sizes = tuple(sizes.values())
        for name, k in sizes.items():  # encoders first, then decoders: the init order of the seed
            setattr(self, f"{name}_encoder", PartEncoder(k, cfg))  # Eqs. (6)-(8)
        for i, (name, k) in enumerate(sizes.items()):
            setattr(self, f"{name}_fc", nn.Linear((i + 1) * h, k))  # Eqs. (9)-(11)

    def forward(self, coarse: Tensor, emb: Tensor) -> Tensor:
        features, outputs = [], []
        by_part = permute_joints(coarse, self.order, self.inverse).split(self.sizes, dim=-1)  # (B, N, K_part) each
        for name, part in zip(self.parts, by_part):
            features.append(getattr(self, f"{name}_encoder")(part, emb))  # Eqs. (6)-(8): (B, N, h)
            # Eqs. (9)-(11): a part is decoded from its features and those of the parts nearer the root.
            outputs.append(getattr(self, f"{name}_fc")(torch.cat(features, dim=-1)))  # (B, N, K_part)
        refined = permute_joints(torch.cat(outputs, dim=-1), self.inverse, self.order)  # (B, N, K) in joint order
        return coarse + refined if self.residual else refined


class HAN(nn.Module):
    """forward(x_t (B, N, K), t (B,) long, cond (B, N, C)) -> HANOutput of two (B, N, K) x0 estimates."""

    def __init__(self, cfg: HANConfig):
        super().__init__()
        self.config = cfg
        self.embed = TimestepEmbedder(cfg.latent_dim, mlp=cfg.time_mlp)  # f_t, into every block
        self.lsm = LatentSpaceMapping(cfg)
        self.ife = IterativeFeatureEnhancement(cfg) if cfg.ife else None
        self.tfp = TemporalFeaturePyramid(cfg) if cfg.tfp else None
        self.head = PredictionHead(cfg)
        self.hmr = HierarchicalMotionRefinement(cfg) if cfg.hmr else None

    def forward(self, x_t: Tensor, t: Tensor, cond: Tensor) -> HANOutput:
        emb = self.embed(t).to(x_t.dtype)  # (B, D); the sinusoid is fp32: follow the data (bf16 inference)
        f_l = self.lsm(x_t, cond, emb)  # (B, N, D)
        f_i = self.ife(f_l, emb) if self.ife is not None else f_l  # (B, N, D)
        f_t = self.tfp(f_i, emb) if self.tfp is not None else f_i  # (B, N, D)
        coarse = self.head(f_i, f_t)  # (B, N, K)
        final = self.hmr(coarse, emb) if self.hmr is not None else coarse  # (B, N, K)
        return HANOutput(coarse=coarse, final=final)
