"""``aptk sweep report``: one self-contained HTML page (plots embedded as PNG) about a sweep's rows.

Sections: what ran; closed-loop success rates per family and mode with Wilson 95% intervals; paired AP/EP task-time
ratios per world (AP and EP of the same world, seed and varied fields) with bootstrap 95% intervals of the
median; task-time distributions; the slowest and the failed episodes with the commands that rerun each
one alone (and record it for Rerun); the replays of datasets; the spec.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import shlex
from pathlib import Path

import pandas as pd

from ..atomic import write_text_atomic
from . import rows
from .runner import EPISODES, SPEC_COPY, read_episodes, read_meta
from .stats import bootstrap_median, wilson

TASKS = (("first", "first_task"), ("second", "second_task"))


def _esc(v) -> str:
    return html.escape("" if v is None else str(v))


def _fmt(v, digits: int = 2) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _table(head: list[str], body: list[list[str]], cls: str = "") -> str:
    th = "".join(f"<th>{_esc(h)}</th>" for h in head)
    trs = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in body)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{trs}</tbody></table>'


def _png(fig) -> str:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return f'<img alt="plot" src="data:image/png;base64,{base64.b64encode(buf.getvalue()).decode("ascii")}">'


def _group(df: pd.DataFrame) -> pd.Series:
    """Family plus the varied fields: the unit a rate is reported for."""
    return df["family"] + df["varied_json"].map(
        lambda s: "" if s in ("{}", None) else " " + " ".join(f"{k}={v}" for k, v in json.loads(s).items())
    )


def success_section(ok: pd.DataFrame) -> str:
    ok = ok[ok["kind"] == "closed_loop"]
    if ok.empty:
        return "<p>No finished closed-loop episode yet.</p>"
    ok = ok.assign(group=_group(ok))
    body, bars = [], []
    for (g, m), d in ok.groupby(["group", "mode"], sort=True):
        cells = [_esc(g), _esc(m.upper()), str(len(d))]
        for _, col in TASKS + (("both", "both"),):
            s = d[f"{col}_success"].fillna(False).astype(bool)
            p, lo, hi = wilson(int(s.sum()), len(s))
            cells.append(f"{int(s.sum())}/{len(s)} = {_fmt(p)} [{_fmt(lo)}, {_fmt(hi)}]")
            if col == "both":
                bars.append((f"{g} {m.upper()}", p, lo, hi))
        body.append(cells)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 0.45 * len(bars) + 1.2))
    y = range(len(bars))
    ax.barh(list(y), [b[1] for b in bars], color=["#3a7bd5" if "AP" in b[0].split()[-1] else "#d5793a" for b in bars])
    ax.errorbar(
        [b[1] for b in bars],
        list(y),
        xerr=[[b[1] - b[2] for b in bars], [b[3] - b[1] for b in bars]],
        fmt="none",
        ecolor="k",
        capsize=3,
    )
    ax.set_yticks(list(y), [b[0] for b in bars])
    ax.set_xlim(0, 1)
    ax.set_xlabel("both tasks done (rate, Wilson 95% interval)")
    ax.invert_yaxis()
    return (
        _table(["family", "mode", "episodes", "first task", "second task", "both tasks"], body)
        + "<p>k/n = rate [Wilson 95% interval].</p>"
        + _png(fig)
    )


def paired(ok: pd.DataFrame) -> pd.DataFrame:
    """One row per (world, seed, varied) that has both an AP and an EP row: the AP/EP time ratios."""
    idx = ["source", "family", "seed", "varied_json"]
    cols = idx + ["mode", "first_task_time_s", "second_task_time_s"]
    d = ok[ok["kind"] == "closed_loop"][cols]
    ap = d[d["mode"] == "ap"].drop(columns="mode")
    ep = d[d["mode"] == "ep"].drop(columns="mode")
    j = ap.merge(ep, on=idx, how="inner", suffixes=("_ap", "_ep"))
    for t, _ in TASKS:
        a, e = j[f"{t}_task_time_s_ap"], j[f"{t}_task_time_s_ep"]
        j[f"{t}_ratio"] = (a / e).where((a > 0) & (e > 0))
    return j


def ratio_section(ok: pd.DataFrame) -> str:
    j = paired(ok)
    if j.empty:
        return "<p>No world has both an AP and an EP row.</p>"
    body, pts = [], []
    for (src, fam), d in j.groupby(["source", "family"], sort=True):
        cells = [_esc(src), _esc(fam), str(len(d))]
        for t, _ in TASKS:
            r = d[f"{t}_ratio"].dropna().tolist()
            med, lo, hi = bootstrap_median(r)
            cells.append(f"{_fmt(med)} [{_fmt(lo)}, {_fmt(hi)}] (n={len(r)})")
            if t == "first" and r:
                pts.append((src, med, lo, hi))
        body.append(cells)
    fam_body = []
    for fam, d in j.groupby("family", sort=True):
        cells = [_esc(fam), str(len(d))]
        for t, _ in TASKS:
            r = d[f"{t}_ratio"].dropna().tolist()
            med, lo, hi = bootstrap_median(r)
            cells.append(f"{_fmt(med)} [{_fmt(lo)}, {_fmt(hi)}] (n={len(r)})")
        fam_body.append(cells)
    out = (
        "<p>AP task time / EP task time of the same world, seed and varied fields, where both finished the task; "
        "median over the pairs with a percentile-bootstrap 95% interval. Below 1: AP was faster.</p>"
        + _table(["world", "family", "pairs", "first task AP/EP", "second task AP/EP"], body)
        + "<h3>Per family</h3>"
        + _table(["family", "pairs", "first task AP/EP", "second task AP/EP"], fam_body)
    )
    if pts:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        pts = pts[:60]
        fig, ax = plt.subplots(figsize=(7, 0.3 * len(pts) + 1.2))
        y = list(range(len(pts)))
        ax.errorbar(
            [p[1] for p in pts], y, xerr=[[p[1] - p[2] for p in pts], [p[3] - p[1] for p in pts]], fmt="o", capsize=3
        )
        ax.axvline(1.0, color="grey", ls="--")
        ax.set_xscale("log")
        ax.set_yticks(y, [p[0] for p in pts])
        ax.invert_yaxis()
        ax.set_xlabel("first task time AP/EP (median, bootstrap 95% interval)")
        out += _png(fig)
    return out


def times_section(ok: pd.DataFrame) -> str:
    d = ok[ok["kind"] == "closed_loop"].assign(group=_group(ok[ok["kind"] == "closed_loop"]))
    series = []
    for t, _ in TASKS:
        for (g, m), dd in d.groupby(["group", "mode"], sort=True):
            v = dd[f"{t}_task_time_s"].dropna().tolist()
            if v:
                series.append((f"{t} {g} {m.upper()}", v))
    if not series:
        return "<p>No finished task yet (task times exist for tasks that were completed).</p>"
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 0.45 * len(series) + 1.2))
    ax.boxplot([v for _, v in series], orientation="horizontal", tick_labels=[s for s, _ in series])
    for i, (_, v) in enumerate(series):
        ax.plot(v, [i + 1] * len(v), "k.", alpha=0.4)
    ax.invert_yaxis()
    ax.set_xlabel("task time (s, simulated clock) of completed tasks")
    body = [
        [_esc(s), str(len(v)), _fmt(float(pd.Series(v).median()), 1), _fmt(min(v), 1), _fmt(max(v), 1)]
        for s, v in series
    ]
    return _table(["task, family, mode", "completed", "median s", "min s", "max s"], body) + _png(fig)


def replay_section(ok: pd.DataFrame) -> str:
    d = ok[ok["kind"] == "replay"]
    if d.empty:
        return "<p>No replay in this sweep.</p>"
    body = []
    for r in d.sort_values(["dataset", "mode", "seed"]).itertuples():
        c = json.loads(r.counts_json or "{}")
        body.append(
            [
                _esc(r.dataset),
                _esc(r.mode.upper()),
                str(r.seed),
                str(r.cycles),
                _fmt(c.get("log_s"), 1),
                _fmt(r.perception_loop_period_s, 3),
                str(r.detections),
                _fmt(r.wall_s, 1),
            ]
        )
    return _table(
        ["dataset", "mode", "seed", "frames processed", "log s", "loop period s", "detected objects", "wall s"], body
    )


def _commands(sweep_dir: Path, key: str) -> str:
    d = shlex.quote(str(sweep_dir))
    return (
        f"<code>aptk sweep episode {_esc(d)} {key}</code><br>"
        f"<code>aptk sweep episode {_esc(d)} {key} --rerun {key}.rrd</code>"
    )


def episodes_section(df: pd.DataFrame, sweep_dir: Path, labels: dict[str, str], *, failed: bool, top: int = 15) -> str:
    if failed:
        d = df[df["error"].notna()]
        if d.empty:
            return "<p>No episode failed.</p>"
        body = [
            [
                f"<code>{_esc(r.key)}</code>",
                _esc(labels.get(r.key, r.source)),
                _esc(r.error),
                f"<code>{_esc(sweep_dir / r.log)}</code>",
                _commands(sweep_dir, r.key),
            ]
            for r in d.itertuples()
        ]
        return _table(["key", "episode", "error", "log", "rerun alone"], body)
    d = df[df["error"].isna()].sort_values("wall_s", ascending=False).head(top)
    body = [
        [
            f"<code>{_esc(r.key)}</code>",
            _esc(labels.get(r.key, r.source)),
            _fmt(r.wall_s, 1),
            _fmt(r.sim_time_s, 1),
            str(r.cycles),
            _esc(r.host),
            _commands(sweep_dir, r.key),
        ]
        for r in d.itertuples()
    ]
    return _table(["key", "episode", "wall s", "simulated s", "cycles", "host", "rerun alone / record for Rerun"], body)


CSS = """body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}
td,th{border:1px solid #ccc;padding:3px 7px;vertical-align:top}
th{background:#f0f0f0}pre{background:#f7f7f7;padding:1em;overflow:auto}code{font-size:0.9em}img{max-width:100%}"""


def build_report(sweep_dir: Path) -> str:
    sweep_dir = Path(sweep_dir)
    meta = read_meta(sweep_dir)
    eps = read_episodes(sweep_dir) if (sweep_dir / EPISODES).is_file() else []
    labels = {e.key: e.label for e in eps}
    df = rows.read_rows(sweep_dir).to_pandas()
    others = 0
    if eps:
        keep = df["key"].isin(labels)
        others = int((~keep).sum())
        df = df[keep]
    ok = df[df["error"].isna()]
    spec_text = (sweep_dir / SPEC_COPY).read_text(encoding="utf-8") if (sweep_dir / SPEC_COPY).is_file() else ""
    runs = meta.get("runs", [])
    missing = max(0, len(eps) - len(df))
    summary = (
        f"<p>{len(eps)} episodes in the spec; {len(df)} rows ({len(ok)} finished, {len(df) - len(ok)} failed), "
        f"{missing} not run yet{f'; {others} rows of earlier specs not shown' if others else ''}. "
        f"Models {_esc(meta.get('models'))}. Clocks: {_esc(', '.join(sorted(set(ok['clock'].dropna())) or ['-']))}. "
        f"Hosts: {_esc(', '.join(sorted(set(df['host'].dropna()))) or '-')}.</p>"
    )
    runs_t = _table(
        ["finished (UTC)", "where", "ran", "failed", "skipped", "wall s"],
        [
            [
                _esc(r.get("finished_utc")),
                _esc(r.get("where")),
                _esc(r.get("ran")),
                _esc(r.get("failed")),
                _esc(r.get("skipped")),
                _esc(r.get("wall_s")),
            ]
            for r in runs
        ],
    )
    parts = [
        f"<h1>Sweep {_esc(meta.get('name'))}</h1>",
        summary,
        "<h2>Runs into this folder</h2>",
        runs_t,
        "<h2>Success rates per family and mode</h2>",
        success_section(ok),
        "<h2>Paired AP/EP ratios per world</h2>",
        ratio_section(ok),
        "<h2>Task times</h2>",
        times_section(ok),
        "<h2>Replays</h2>",
        replay_section(ok),
        "<h2>Slowest episodes</h2>",
        episodes_section(df, sweep_dir, labels, failed=False),
        "<h2>Failed episodes</h2>",
        episodes_section(df, sweep_dir, labels, failed=True),
        f"<h2>Spec</h2><p><code>{_esc(meta.get('spec'))}</code></p><pre>{_esc(spec_text)}</pre>",
    ]
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>aptk sweep {_esc(meta.get('name'))}</title>"
        f"<style>{CSS}</style></head><body>{''.join(parts)}</body></html>\n"
    )


def write_report(sweep_dir: Path, out: Path) -> Path:
    write_text_atomic(out, build_report(sweep_dir))
    return out
