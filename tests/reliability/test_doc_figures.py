"""Figures in docs come from the benchmark JSON: each marked block is rendered from
bench/results/<bench>.json and must match the doc, so a re-run benchmark cannot leave a stale doc.

Regenerate the blocks after re-running a benchmark:

    .venv/bin/python tests/reliability/test_doc_figures.py --write
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _ingest(d: dict) -> str:
    r, g, raw, png, rp, lim = d["ratios"], d["goals"], d["ingest_raw"], d["ingest_png"], d["read_pass"], d["encode_limit"]
    rec, m = d["recording"], d["machine"]
    return "\n".join([
        f"`bench/results/ingest_throughput.json` ({rec['bytes'] / 1e9:.2f} GB, {rec['frames']:,} frames, "
        f"{rec['width']}x{rec['height']}; load average {m['load_avg_1m_at_start']:.1f} at the start):",
        "",
        "| | committed run | goal |",
        "| --- | --- | --- |",
        f"| rosbags read pass | {rp['seconds']:.2f} s, {rp['cpu_s']:.2f} s CPU | |",
        f"| PNG encoding limit, {lim['workers']} threads | {lim['seconds_all_frames']:.1f} s | |",
        f"| ingest `raw` | {raw['wall_s']:.1f} s, {raw['cpu_s']:.1f} s CPU, {raw['frames_per_s']:.0f} frames/s | |",
        f"| ingest `png` | {png['wall_s']:.1f} s, {png['cpu_s']:.1f} s CPU, {png['frames_per_s']:.0f} frames/s | |",
        f"| png throughput / encoding limit | {r['png_throughput_over_encode_limit']:.2f} | >= {g['png_throughput_over_encode_limit_min']} |",
        f"| png: encoding CPU / ingest CPU | {r['png_encode_cpu_over_ingest_cpu']:.2f} "
        f"(bound from its measured parts: {d['lower_bounds']['png_encode_cpu_over_ingest_cpu_max']:.2f}) | |",
        f"| raw ingest / read pass, wall | {r['raw_ingest_over_read_pass']:.1f} | <= {g['raw_ingest_over_read_pass_max']} |",
        f"| peak RSS | {max(raw['peak_rss_mb'], png['peak_rss_mb']):.0f} MB | < {g['peak_rss_mb_max']} MB |",
    ])


def _sim(d: dict) -> str:
    raw, jpg, ro, lr, m = d["record_raw"], d["record_jpeg"], d["render_only"], d["long_run"], d["machine"]
    return "\n".join([
        f"`bench/results/sim_render.json` ({d['width']}x{d['height']}, {m['cpus']} CPUs, load average {m['load_avg_1min']:.1f}):",
        "",
        "```",
        f"render only            {ro['ms_per_render']:.1f} ms per render ({ro['cpu_ms_per_render']:.1f} ms CPU)",
        f"render + record (raw)  {raw['frames_per_s']:.1f} frames/s ({raw['frames_per_s'] / 30:.2f}x the 30 frames/s target), "
        f"{raw['frames_per_cpu_s']:.1f} frames per CPU-second",
        f"render + record (JPEG) {jpg['frames_per_s']:.1f} frames/s ({jpg['frames_per_s'] / 30:.2f}x target), "
        f"{jpg['frames_per_cpu_s']:.1f} frames per CPU-second",
        f"long run               {lr['frames']} frames, RSS {lr['rss_start_mb']:.0f} -> {lr['rss_end_mb']:.0f} MB",
        "```",
    ])


BLOCKS = {"ingest_throughput": ("docs/ingest.md", _ingest), "sim_render": ("docs/simulator.md", _sim)}


def _block_re(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- figures: bench/results/{name}.json[^>]*-->\n)(.*?)(\n<!-- /figures -->)", re.S)


def rendered(name: str) -> str:
    return BLOCKS[name][1](json.loads((ROOT / "bench" / "results" / f"{name}.json").read_text()))


def test_doc_figures_match_the_benchmark_json():
    for name, (doc, _fn) in BLOCKS.items():
        text = (ROOT / doc).read_text()
        m = _block_re(name).search(text)
        assert m, f"{doc} has no figures block for {name}"
        assert m.group(2) == rendered(name), (
            f"{doc}: the figures of {name} differ from bench/results/{name}.json; "
            f"run `.venv/bin/python tests/reliability/test_doc_figures.py --write`")


if __name__ == "__main__" and "--write" in sys.argv:
    for name, (doc, _fn) in BLOCKS.items():
        p = ROOT / doc
        text = p.read_text()
        block = rendered(name)
        new, n = _block_re(name).subn(lambda m, block=block: m.group(1) + block + m.group(3), text)
        assert n == 1, f"{doc}: no figures block for {name}"
        p.write_text(new)
        print(f"updated {doc}")
