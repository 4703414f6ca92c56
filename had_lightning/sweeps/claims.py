"""The directions the paper claims in Sec. 4.5, checked on our numbers.

Each claim is "row A is lower than row B on metric m" (every metric is lower-is-better),
and its verdict is one of three (``evaluation.paired.Verdict``):

* with both rows' per-take values (``per_take.json`` of ``test --out``, one per seed): the
  paired bootstrap 95 % interval of mean(A - B) over the same takes (and seeds): ``holds``
  below 0, ``reversed`` above 0, ``unresolved`` across 0;
* without them, on the rows' means and stds over seeds: ``holds`` / ``reversed`` when the gap
  is bigger than the two stds added, else ``unresolved``; one seed is always ``unresolved``.

``holds`` (the attribute) is only the direction of our means; ``verdict()`` says which rule
gave the outcome.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..evaluation.paired import PairedResult, Verdict, common_takes, compare
from . import paper
from .tables import MEAN_POSE_ROW, PaperTable

#: Fewest shared takes for a paired interval (fewer: the means-and-stds rule).
MIN_PAIRED_TAKES = 2


@dataclass
class Claim:
    text: str
    lower: str  # row key expected lower
    higher: str
    metric: str
    holds: bool | None = None  # our means point the claimed way (None: a row is missing)
    clear: bool | None = None  # the gap is bigger than the stds added (None: a row has 1 seed)
    paired: PairedResult | None = None  # the paired interval, where both rows have per-take values
    ours: tuple[float, float] | None = None
    paper: tuple[float, float] | None = None
    labels: tuple[str, str] = ("", "")  # the two rows as the table names them

    def outcome(self) -> Verdict | None:
        """holds / reversed / unresolved (module docstring); None: not measured."""
        if self.holds is None:
            return None
        if self.paired is not None:
            return self.paired.verdict
        if self.clear:
            return Verdict.holds if self.holds else Verdict.reversed
        return Verdict.unresolved

    def verdict(self) -> str:
        outcome = self.outcome()
        if outcome is None:
            return "not measured"
        if self.paired is not None:
            p = self.paired
            basis = f"paired 95 % [{p.low:+.2f}, {p.high:+.2f}], {p.takes} takes, {p.seeds[0]}×{p.seeds[1]} seeds"
        else:
            basis = "1 seed" if self.clear is None else "gap against stds"
        return f"{outcome.value} ({basis})"

    def line(self) -> str:
        """``claim, metric: A x vs B y (paper x' vs y'): verdict`` with A the row expected lower."""
        name = paper.METRICS[self.metric][0]
        a, b = self.labels
        ours = f"{a} {self.ours[0]:.2f} vs {b} {self.ours[1]:.2f}" if self.ours else f"{a} vs {b}: –"
        theirs = f" (paper {self.paper[0]:.2f} vs {self.paper[1]:.2f})" if self.paper else ""
        return f"{self.text}, {name}: {ours}{theirs}: **{self.verdict()}**"


def _paired(a, b, metric: str) -> PairedResult | None:
    """The paired interval of rows a and b on ``metric`` where both have per-take values."""
    if not a.per_take or not b.per_take:
        return None
    takes = [t for t in common_takes([*a.per_take, *b.per_take])
             if all(metric in run[t] for run in (*a.per_take, *b.per_take))]
    if len(takes) < MIN_PAIRED_TAKES:
        return None
    return compare(a.per_take, b.per_take, metric, takes)


def check(table: PaperTable, claims: list[Claim]) -> list[Claim]:
    for c in claims:
        a, b = table.row(c.lower), table.row(c.higher)
        if a is None or b is None:
            continue
        c.labels = tuple(r.label + (f" ({', '.join(v for v in r.marks.values() if v and v != '✓')})"
                                    if any(v and v != "✓" for v in r.marks.values()) else "") for r in (a, b))
        if a.paper.get(c.metric) is not None and b.paper.get(c.metric) is not None:
            c.paper = (a.paper[c.metric], b.paper[c.metric])
        sa, sb = a.ours.get(c.metric), b.ours.get(c.metric)
        if sa is None or sb is None:
            continue
        c.ours = (sa.mean, sb.mean)
        c.holds = sa.mean < sb.mean
        if sa.std is not None and sb.std is not None:
            c.clear = abs(sb.mean - sa.mean) > (sa.std + sb.std)
        c.paired = _paired(a, b, c.metric)
    return claims


def _beats(text: str, lower: str, higher: str, metrics: tuple[str, ...]) -> list[Claim]:
    return [Claim(text, lower, higher, m) for m in metrics]


def table1_claims(table: PaperTable) -> list[Claim]:
    baselines = ("agrol", "agrol_mlp", "avatarposer")
    return check(table, [
        *[c for b in baselines for c in _beats(f"HAD beats {paper.DISPLAY.get(b, b)}", "had", b, ("mpjpe", "jitter"))],
        Claim("HAN-AP is more accurate than HAN-SP", "han_ap", "han_sp", "mpjpe"),
        Claim("HAN-SP is smoother than HAN-AP", "han_sp", "han_ap", "jitter"),
        Claim("HAD is more accurate than HAN-SP", "had", "han_sp", "mpjpe"),
        Claim("HAD is smoother than HAN-AP", "had", "han_ap", "jitter"),
    ])


def relative_to(table: PaperTable, method: str = "had", baseline: str = "agrol") -> list[str]:
    """The paper's relative claims (Sec. 4.4): HAD's MPJPE change against AGRoL's, and its
    change in *excess* jitter, i.e. jitter above the ground truth's own (J - J_GT)."""
    a, b, gt = table.row(method), table.row(baseline), table.row("GT")
    if a is None or b is None or gt is None:
        return []

    def changes(values) -> tuple[float, float] | None:
        (pa, pb, jg, ja, jb) = values
        if None in (pa, pb, jg, ja, jb) or pb == 0 or jb == jg:
            return None
        return 100 * (pa - pb) / pb, 100 * ((ja - jg) - (jb - jg)) / (jb - jg)

    def mean(row, m):
        stat = row.ours.get(m)
        return None if stat is None else stat.mean

    ours = changes([mean(a, "mpjpe"), mean(b, "mpjpe"), mean(gt, "jitter"), mean(a, "jitter"), mean(b, "jitter")])
    theirs = changes([a.paper.get("mpjpe"), b.paper.get("mpjpe"), gt.paper.get("jitter"),
                      a.paper.get("jitter"), b.paper.get("jitter")])
    lines = []
    for i, what in enumerate(("MPJPE", "excess jitter (J - J_GT)")):
        o = f"{ours[i]:+.1f} %" if ours else "–"
        t = f"{theirs[i]:+.1f} %" if theirs else "–"
        text = paper.TABLE1_TEXT_CHANGES.get(what) if (method, baseline) == ("had", "agrol") else None
        t += f" (Sec. 4.4: {text:+.2f} %)" if text is not None else ""
        lines.append(f"{a.label} vs {b.label}, {what}: ours {o}, paper's Table 1 {t}")
    return lines


def table2_claims(table: PaperTable) -> list[Claim]:
    return check(table, [
        Claim("IFE improves MPJPE over LSM", "lsm_ife", "lsm", "mpjpe"),
        Claim("IFE increases jitter over LSM", "lsm", "lsm_ife", "jitter"),
        Claim("TFP reduces jitter over LSM", "lsm_tfp", "lsm", "jitter"),
        Claim("SP is smoother than AP", "lsm_ife_tfp_sp", "lsm_ife_tfp_ap", "jitter"),
        Claim("AP is more accurate than SP", "lsm_ife_tfp_ap", "lsm_ife_tfp_sp", "mpjpe"),
        *_beats("IS helps HAN-SP", "han_sp_w_is", "han_sp_wo_is", ("mpjpe", "jitter")),
        *_beats("IS helps HAN-AP", "han_ap_w_is", "han_ap_wo_is", ("mpjpe", "jitter")),
        Claim("HAN-AP (w IS) is more accurate than HAN-SP (w IS)", "han_ap_w_is", "han_sp_w_is", "mpjpe"),
        Claim("HAN-SP (w IS) is smoother than HAN-AP (w IS)", "han_sp_w_is", "han_ap_w_is", "jitter"),
    ])


def table3_claims(table: PaperTable) -> list[Claim]:
    metrics = ("mpjre", "mpjpe", "mpjve", "jitter")
    return check(table, [*_beats("AMR beats PMR", "amr_only", "pmr_only", metrics),
                         *_beats("HAD beats AMR", "had", "amr_only", metrics),
                         *_beats("HAD beats PMR", "had", "pmr_only", metrics)])


def table4_claims(table: PaperTable) -> list[Claim]:
    best = "0.25/8"
    claims = [Claim(f"25% PMR beats {share:.0%} at R = 8", best, f"{share:g}/8", m)
              for share in (0.5, 0.75) for m in ("mpjpe", "jitter")]
    claims += [Claim(f"R = 8 beats R = {r}", best, f"0.25/{r}", m) for r in (2, 5, 10, 100, 1000)
               for m in ("mpjpe", "jitter")]
    for row in table.rows:  # a subset's R = 1000 against R = 8 on the same takes
        parts = row.key.split("/")
        if len(parts) == 3 and parts[1] != "8" and table.row(f"{parts[0]}/8/{parts[2]}") is not None:
            claims += [Claim(f"R = 8 beats R = {parts[1]} ({parts[2]})", f"{parts[0]}/8/{parts[2]}", row.key, m)
                       for m in ("mpjpe", "jitter")]
    return check(table, claims)


def table5_claims(table: PaperTable) -> list[Claim]:
    """On each fold (and recipe): HAD beats each other method; and on each fold, every
    other recipe beats "plain" for each method (row keys ``method/fold[/recipe]``)."""
    keys = [r.key.split("/") for r in table.rows if r.n]
    claims = []
    for method, fold, *recipe in keys:
        if method == "had":
            for other, f, *r in keys:
                if other not in ("had", MEAN_POSE_ROW) and (f, r) == (fold, recipe):
                    where = "/".join([fold, *recipe])
                    claims += [Claim(f"HAD beats {paper.DISPLAY[other]} on {where}", f"had/{where}",
                                     f"{other}/{where}", m) for m in ("mpjpe", "mpjve", "hand_pe", "jitter")]
            if table.row(f"{MEAN_POSE_ROW}/{fold}") is not None:  # the floor: the training data's mean pose
                where = "/".join([fold, *recipe])
                claims.append(Claim(f"HAD beats the mean pose on {where}", f"had/{where}", f"{MEAN_POSE_ROW}/{fold}",
                                    "mpjpe"))
        if recipe and recipe != ["plain"] and table.row(f"{method}/{fold}/plain") is not None:
            claims += [Claim(f"{recipe[0]} beats plain ({paper.DISPLAY[method]}, {fold})", f"{method}/{fold}/{recipe[0]}",
                             f"{method}/{fold}/plain", m) for m in ("mpjpe", "jitter")]
    return check(table, claims)


CLAIMS = {"table1": table1_claims, "table2": table2_claims, "table3": table3_claims, "table4": table4_claims, "table5": table5_claims}


def claims_markdown(table: PaperTable) -> str:
    if table.name not in CLAIMS:
        return ""
    lines = [c.line() for c in CLAIMS[table.name](table)]
    if table.name == "table1":
        lines += relative_to(table)
    return "\n".join(f"- {line}" for line in lines)
