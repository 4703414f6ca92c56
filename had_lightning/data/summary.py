"""What ``data prepare`` and ``data info`` print about a cache: takes and minutes by skeleton, source and split."""

from __future__ import annotations

from .splits import EXCLUDED, SIDES


def summary_rows(manifest: dict, key: str = "mapping") -> list[dict]:
    """Sequences and minutes per ``key`` (``mapping``: the source skeleton; ``source``: the
    first folder of the take id, e.g. cmu, bandai2) and split, plus a total row ``all``."""
    table: dict[tuple[str, str], list[float]] = {}
    for e in manifest["takes"]:
        if not e.get("file") or e["split"] not in SIDES:
            continue
        group = e.get(key) or (e["take"].split("/", 1)[0] if key == "source" else "?")
        cell = table.setdefault((group, e["split"]), [0, 0.0])
        cell[0] += 1
        cell[1] += e["minutes"]
    rows = []
    for group in sorted({k[0] for k in table}):
        row = {"source": group}
        for side in SIDES:
            n, m = table.get((group, side), [0, 0.0])
            row[side] = (n, m)
        rows.append(row)
    total = {"source": "all"}
    for side in SIDES:
        total[side] = (sum(r[side][0] for r in rows), sum(r[side][1] for r in rows))
    rows.append(total)
    return rows


def _table(rows: list[dict], title: str) -> list[str]:
    lines = [f"| {title} | train | val | test | total |", "|---|---|---|---|---|"]
    for r in rows:
        cells = [f"{r[s][0]} seq, {r[s][1]:.2f} min" for s in SIDES]
        n = sum(r[s][0] for s in SIDES)
        m = sum(r[s][1] for s in SIDES)
        lines.append(f"| {r['source']} | " + " | ".join(cells) + f" | {n} seq, {m:.2f} min |")
    return lines


def format_summary(manifest: dict) -> str:
    """Two tables (by source skeleton, by source), the split's shares, exclusions and failures."""
    rows = summary_rows(manifest)
    minutes = sum(rows[-1][s][1] for s in SIDES) or 1.0
    lines = _table(rows, "skeleton")
    lines.append("")
    lines += _table(summary_rows(manifest, "source"), "source")
    share = " / ".join(f"{s} {100 * rows[-1][s][1] / minutes:.0f}%" for s in SIDES)
    lines.append(f"\nsplit by minutes: {share}")
    excluded = [e for e in manifest["takes"] if e["split"] == EXCLUDED]
    failed = [e for e in manifest["takes"] if e.get("error")]
    if excluded:
        lines.append(f"excluded: {len(excluded)} (" + "; ".join(f"{e['take']}: {e.get('note', '')}" for e in excluded[:5]) + ")")
    for folder, count in sorted((manifest.get("left_out") or {}).items()):
        lines.append(f"left out: {count} take(s) of {folder}/ (the split's folders: none)")
    if failed:
        lines.append(f"failed: {len(failed)}")
        lines += [f"  {e['error']}" for e in failed]
    return "\n".join(lines)
