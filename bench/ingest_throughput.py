"""Ingest throughput and memory against the limits measured in the same run.

    .venv/bin/python -m bench.ingest_throughput [--size-gb 2.0] [--width 640 --height 480]
    (--size-gb 0.3 --base-frames 30 for a quick iteration)

1. Records a simulator run at 640x480 (raw rgb8 + 16UC1 depth, ROS1 bag) and, unless --full-sim,
   loops it (stamps shifted) into a recording of --size-gb; the simulator renders ~4 frames/s here.
2. (a) raw read limit: rosbags AnyReader iterates and deserializes every message (cache warm),
   measured right before and after the raw ingest (the mean is used: the cores are shared).
3. (b) encoding limit: cv2 PNG encoding of a sample of the same frames on --workers threads and
   nothing else, scaled to all frames, measured right before and after the png ingest.
4. ``aptk ingest`` with --image-codec raw and png, each in a child process that reports its peak
   RSS and CPU (user, system) per thread; and png on the un-looped short recording, to see that
   memory does not grow with length.
5. Lower bounds from the parts an ingest cannot avoid, measured alone: sha256 of the input, zstd-1
   of the images, and writing the output's bytes to a new file (here mostly the kernel filling fresh
   page-cache pages).
Prints MB/s, frames/s and the ratios; writes bench/results/ingest_throughput.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def _peak_rss_mb() -> float:
    """VmHWM of this process (ru_maxrss would carry the parent's high-water mark across fork+exec)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _child(args: argparse.Namespace) -> None:
    """Run one ingest in this process; print wall time, CPU time per thread kind and peak RSS as JSON."""
    import threading

    import psutil

    from toolkit.ingest.core import IngestOptions, ingest

    proc, names, cpu, stop = psutil.Process(), {}, {}, threading.Event()

    def monitor() -> None:
        while not stop.is_set():
            for t in threading.enumerate():
                if t.native_id:
                    names[t.native_id] = t.name.rsplit("_", 1)[0]
            for th in proc.threads():
                cpu[th.id] = (th.user_time, th.system_time)
            stop.wait(0.05)

    mon = threading.Thread(target=monitor, name="bench-monitor", daemon=True)
    mon.start()
    c0 = time.process_time()
    t0 = time.perf_counter()
    s = ingest([Path(args.child_log)], Path(args.child_out),
               IngestOptions(image_codec=args.child_codec, quiet=True, force=True, workers=args.workers))
    wall = time.perf_counter() - t0
    cpu_s = time.process_time() - c0
    stop.set()
    mon.join()
    threads: dict[str, float] = {}
    sys_threads: dict[str, float] = {}
    for tid, (user, system) in cpu.items():
        n = names.get(tid, "other")
        if n != "bench-monitor":
            threads[n] = round(threads.get(n, 0.0) + user + system, 2)
            sys_threads[n] = round(sys_threads.get(n, 0.0) + system, 2)
    print(json.dumps({"wall_s": wall, "cpu_s": cpu_s, "cpu_s_by_thread": threads, "sys_s_by_thread": sys_threads, "peak_rss_mb": _peak_rss_mb(),
                      "frames": s.frames, "messages": s.messages, "bytes": s.bytes_in}))


def _run_child(log: Path, out: Path, codec: str, workers: int) -> dict:
    cmd = [sys.executable, "-m", "bench.ingest_throughput", "--child-log", str(log), "--child-out", str(out),
           "--child-codec", codec, "--workers", str(workers)]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
    if res.returncode != 0:
        raise SystemExit(f"ingest child failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _loop_bag(src: Path, dst: Path, target_bytes: int) -> int:
    """Repeat ``src``'s messages with shifted stamps until ``dst`` holds ``target_bytes``; returns loops."""
    from rosbags.rosbag1 import Reader, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    size = src.stat().st_size
    loops = max(1, round(target_bytes / size))
    with Reader(src) as r:
        span = r.end_time - r.start_time + 100_000_000
        types: dict = {}
        for c in r.connections:
            types.update(get_types_from_msg(c.msgdef.data, c.msgtype))
        store.register(types)
        with Writer(dst) as w:
            conns = {}
            for c in r.connections:
                conns[c.id] = w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest)
            stamped = {c.id for c in r.connections if c.topic not in ("/sim/world", "/instruction", "/tf_static")}
            for k in range(loops):
                shift = k * span
                for c, t, raw in r.messages():
                    if k and c.id not in stamped:
                        continue
                    if shift and c.topic not in ("/sim/world", "/instruction"):
                        raw = _shift(store, raw, c.msgtype, shift)
                    w.write(conns[c.id], t + shift, raw)
    return loops


def _shift(store, raw: bytes, typ: str, shift: int) -> bytes:
    msg = store.deserialize_ros1(raw, typ)

    def move(h):
        ns = h.stamp.sec * 1_000_000_000 + h.stamp.nanosec + shift
        h.stamp = type(h.stamp)(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    if hasattr(msg, "header"):
        move(msg.header)
    if hasattr(msg, "transforms"):
        for tr in msg.transforms:
            move(tr.header)
    if typ == "std_msgs/msg/String" and msg.data.startswith('{"stamp_ns"'):
        d = json.loads(msg.data)
        d["stamp_ns"] += shift
        msg = type(msg)(data=json.dumps(d, separators=(",", ":")))
    return bytes(store.serialize_ros1(msg, typ))


def _read_pass(log: Path) -> tuple[float, float, int]:
    from rosbags.highlevel import AnyReader

    t0, c0 = time.perf_counter(), time.process_time()
    n = 0
    with AnyReader([log]) as r:
        for c, _t, raw in r.messages():
            r.deserialize(raw, c.msgtype)
            n += 1
    return time.perf_counter() - t0, time.process_time() - c0, n


def _encode_limit(log: Path, sample: int, workers: int) -> dict:
    """Seconds per (rgb, depth) pair for PNG on ``workers`` threads, and per image on one core."""
    import cv2
    import numpy as np
    from rosbags.highlevel import AnyReader

    rgbs, depths = [], []
    with AnyReader([log]) as r:
        conns = [c for c in r.connections if c.topic in ("/camera/color/image_raw", "/camera/aligned_depth_to_color/image_raw")]
        for c, _t, raw in r.messages(connections=conns):
            m = r.deserialize(raw, c.msgtype)
            arr = np.frombuffer(m.data, np.uint8)
            if m.encoding == "rgb8":
                if len(rgbs) < sample:
                    rgbs.append(arr.reshape(m.height, m.width, 3).copy())
            elif len(depths) < sample:
                depths.append(arr.view("<u2").reshape(m.height, m.width).copy())
            if len(rgbs) >= sample and len(depths) >= sample:
                break
    n = min(len(rgbs), len(depths))

    def enc_rgb(px):
        return cv2.imencode(".png", cv2.cvtColor(px, cv2.COLOR_RGB2BGR))[1]

    def enc_depth(px):
        return cv2.imencode(".png", px)[1]

    t0 = time.perf_counter()
    for px in rgbs[:10]:
        enc_rgb(px)
    one_rgb = (time.perf_counter() - t0) / 10
    t0 = time.perf_counter()
    for px in depths[:10]:
        enc_depth(px)
    one_depth = (time.perf_counter() - t0) / 10
    with ThreadPoolExecutor(workers) as pool:
        t0, c0 = time.perf_counter(), time.process_time()
        futs = [pool.submit(enc_rgb, rgbs[i]) for i in range(n)] + [pool.submit(enc_depth, depths[i]) for i in range(n)]
        for f in futs:
            f.result()
        par = (time.perf_counter() - t0) / n
        par_cpu = (time.process_time() - c0) / n
    # what the raw codec costs besides reading: zstd level 1 of the same bytes
    import zstandard

    blob = b"".join(x.tobytes() for x in rgbs[:n]) + b"".join(x.tobytes() for x in depths[:n])
    c0 = time.process_time()
    comp = zstandard.ZstdCompressor(level=1).compress(blob)
    zstd_cpu = (time.process_time() - c0) / n
    return {"pair_s_parallel": par, "pair_cpu_s": par_cpu, "rgb_s_one_core": one_rgb, "depth_s_one_core": one_depth,
            "sample_pairs": float(n), "zstd1_cpu_s_per_pair": zstd_cpu, "zstd1_ratio": len(comp) / len(blob)}


def _sha256_cpu(path: Path) -> float:
    import hashlib

    c0 = time.process_time()
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(8 << 20):
            h.update(chunk)
    return time.process_time() - c0


def _dir_bytes(d: Path) -> int:
    return sum(f.stat().st_size for f in d.rglob("*") if f.is_file())


def _write_cpu(path: Path, nbytes: int) -> float:
    """CPU seconds (user + system) to write ``nbytes`` to a new file ``path`` (the caller removes it).

    Here that is mostly the kernel copying into fresh page-cache pages (perf: copy_folio_from_iter),
    a cost every ingest pays for its output and the read pass never does.
    """
    buf = memoryview(os.urandom(8 << 20))
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        left = nbytes
        while left > 0:
            left -= os.write(fd, buf[: min(left, len(buf))])
    finally:
        os.close(fd)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size-gb", type=float, default=2.0)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--base-frames", type=int, default=120, help="frames the simulator renders before looping")
    ap.add_argument("--full-sim", action="store_true", help="simulate the whole recording (slow: ~4 frames/s)")
    ap.add_argument("--workers", type=int, default=2, help="cores the ingest and the encoding limit use")
    ap.add_argument("--workdir", default=None, help="where the recording goes (default: a temporary directory)")
    ap.add_argument("--keep", action="store_true")
    ap.add_argument("--out", default=str(RESULTS / "ingest_throughput.json"))
    ap.add_argument("--child-log")
    ap.add_argument("--child-out")
    ap.add_argument("--child-codec")
    args = ap.parse_args()
    if args.child_log:
        _child(args)
        return

    from toolkit.sim.record import record_run
    from toolkit.sim.world import load_world

    work = Path(args.workdir or tempfile.mkdtemp(prefix="aptk-bench-ingest-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        world = load_world("indoor-controlled")
        base = work / "base.bag"
        big = work / "big.bag"
        t0 = time.perf_counter()
        frame_bytes = args.width * args.height * 5  # rgb8 + 16UC1
        if args.full_sim:
            n_frames = int(args.size_gb * 1e9 / frame_bytes)
            record_run(world, big, fmt="ros1", width=args.width, height=args.height, max_frames=n_frames,
                       duration_s=n_frames / 15.0 + 1, quiet=True, force=True)
            base = big
            loops = 1
        else:
            record_run(world, base, fmt="ros1", width=args.width, height=args.height, max_frames=args.base_frames,
                       duration_s=args.base_frames / 15.0 + 1, quiet=True, force=True)
            loops = _loop_bag(base, big, int(args.size_gb * 1e9))
        make_s = time.perf_counter() - t0
        size = big.stat().st_size
        print(f"recording: {size / 1e9:.2f} GB ({loops} loops of a {base.stat().st_size / 1e6:.0f} MB simulator run) "
              f"in {make_s:.0f} s")

        _read_pass(big)  # warm the page cache
        load0 = os.getloadavg()[0]
        # Each limit is measured right before and right after the ingest it is compared with, and the
        # mean is used: the 2 cores are shared, and the load changes within minutes.
        r1 = _read_pass(big)
        raw_res = _run_child(big, work / "ds_raw", "raw", args.workers)
        r2 = _read_pass(big)
        read_s, read_cpu, n_msgs = (r1[0] + r2[0]) / 2, (r1[1] + r2[1]) / 2, r1[2]
        print(f"(a) raw read pass (rosbags, deserialize all): {read_s:.2f} s ({read_cpu:.2f} s CPU), "
              f"{size / 1e6 / read_s:.0f} MB/s, {n_msgs} messages (mean of {r1[0]:.2f} s before and "
              f"{r2[0]:.2f} s after the raw ingest)")
        frames = raw_res["frames"]
        enc1 = _encode_limit(big, 60, args.workers)
        png_res = _run_child(big, work / "ds_png", "png", args.workers)
        enc2 = _encode_limit(big, 60, args.workers)
        enc = {k: (enc1[k] + enc2[k]) / 2 for k in enc1}
        enc["pair_s_parallel_before_after"] = [enc1["pair_s_parallel"], enc2["pair_s_parallel"]]
        limit_s = enc["pair_s_parallel"] * frames
        print(f"(b) PNG encoding limit on {args.workers} threads: {enc['pair_s_parallel'] * 1e3:.1f} ms per rgb+depth pair "
              f"-> {limit_s:.1f} s for {frames} frames (one core: rgb {enc['rgb_s_one_core'] * 1e3:.1f} ms, "
              f"depth {enc['depth_s_one_core'] * 1e3:.1f} ms)")
        sha_cpu = _sha256_cpu(big)
        print(f"    parts of a raw ingest (CPU): sha256 of the file {sha_cpu:.1f} s, zstd level 1 of the images "
              f"{enc['zstd1_cpu_s_per_pair'] * frames:.1f} s (ratio {enc['zstd1_ratio']:.2f})")
        short_res = _run_child(base, work / "ds_short", "png", args.workers)

        # Lower bounds from the parts each ingest cannot avoid, measured here (CPU seconds):
        # raw = read + deserialize (the read pass) + sha256 of the input + zstd-1 of the images + writing
        # its output; png = the encoding + sha256 + read + writing its output. Spread over the cores.
        raw_out, png_out = _dir_bytes(work / "ds_raw"), _dir_bytes(work / "ds_png")
        # both files kept until both are written: a write into just-freed page cache is cheaper
        raw_write_cpu = _write_cpu(work / "write-cost-raw.bin", raw_out)
        png_write_cpu = _write_cpu(work / "write-cost-png.bin", png_out)
        for f in ("write-cost-raw.bin", "write-cost-png.bin"):
            (work / f).unlink()
        zstd_cpu = enc["zstd1_cpu_s_per_pair"] * frames
        raw_floor_cpu = read_cpu + sha_cpu + zstd_cpu + raw_write_cpu
        raw_floor_ratio = raw_floor_cpu / args.workers / read_cpu
        png_floor_cpu = enc["pair_cpu_s"] * frames + sha_cpu + read_cpu + png_write_cpu
        png_best_cpu_ratio = enc["pair_cpu_s"] * frames / png_floor_cpu
        print(f"    writing the output alone (CPU): raw {raw_out / 1e6:.0f} MB {raw_write_cpu:.1f} s, "
              f"png {png_out / 1e6:.0f} MB {png_write_cpu:.1f} s")
        print(f"    lower bound of a raw ingest: read {read_cpu:.1f} + sha256 {sha_cpu:.1f} + zstd {zstd_cpu:.1f} + "
              f"write {raw_write_cpu:.1f} = {raw_floor_cpu:.1f} s CPU; on {args.workers} cores "
              f">= {raw_floor_ratio:.1f}x the read pass")
        print(f"    best png CPU ratio: encoding / (encoding + sha256 + read + write) = {png_best_cpu_ratio:.2f}")

        raw_ratio = raw_res["wall_s"] / read_s
        png_ratio = limit_s / png_res["wall_s"]
        png_cpu_ratio = enc["pair_cpu_s"] * frames / png_res["cpu_s"]
        mem_growth = png_res["peak_rss_mb"] / short_res["peak_rss_mb"]
        rows = [
            ("ingest raw", raw_res),
            ("ingest png", png_res),
            (f"ingest png (short, {base.stat().st_size / 1e6:.0f} MB)", short_res),
        ]
        for name, r in rows:
            print(f"{name:<32} {r['wall_s']:7.2f} s ({r['cpu_s']:6.1f} s CPU)  {r['bytes'] / 1e6 / r['wall_s']:7.1f} MB/s  "
                  f"{r['frames'] / r['wall_s']:6.1f} frames/s  peak RSS {r['peak_rss_mb']:.0f} MB")
        for name, r in rows[:2]:
            print(f"    {name} CPU by thread: " + ", ".join(f"{k} {v:.1f} s" for k, v in sorted(
                r["cpu_s_by_thread"].items(), key=lambda kv: -kv[1]) if v >= 0.05))
        print(f"ratio raw ingest / raw read pass      = {raw_ratio:.2f}  (goal <= 2); "
              f"CPU time ratio {raw_res['cpu_s'] / read_cpu:.2f}")
        print(f"ratio png throughput / encoding limit = {png_ratio:.2f}  (goal >= 0.8); "
              f"CPU: encoding / whole ingest = {png_cpu_ratio:.2f}")
        print(f"peak RSS {png_res['peak_rss_mb']:.0f} MB for {size / 1e9:.2f} GB (goal < 500 MB); "
              f"long/short log = {mem_growth:.2f} (flat = 1)")
        result = {
            "bench": "ingest_throughput",
            "machine": {"cpus": os.cpu_count(), "load_avg_1m_at_start": load0, "load_avg_1m_at_end": os.getloadavg()[0],
                        "note": "2 cores shared with other jobs: wall-clock ratios depend on the load"},
            "recording": {"bytes": size, "loops": loops, "base_bytes": base.stat().st_size, "frames": frames,
                          "messages": n_msgs, "width": args.width, "height": args.height, "make_s": make_s},
            "read_pass": {"seconds": read_s, "cpu_s": read_cpu, "mb_per_s": size / 1e6 / read_s,
                          "seconds_before_after": [r1[0], r2[0]]},
            "encode_limit": {**enc, "seconds_all_frames": limit_s, "workers": args.workers},
            "ingest_raw": {**raw_res, "mb_per_s": size / 1e6 / raw_res["wall_s"], "frames_per_s": frames / raw_res["wall_s"]},
            "ingest_png": {**png_res, "mb_per_s": size / 1e6 / png_res["wall_s"], "frames_per_s": frames / png_res["wall_s"]},
            "ingest_png_short": short_res,
            "raw_parts_cpu_s": {"sha256": sha_cpu, "zstd1_images": zstd_cpu},
            "output_bytes": {"raw": raw_out, "png": png_out},
            "write_output_cpu_s": {"raw": raw_write_cpu, "png": png_write_cpu},
            "lower_bounds": {"raw_ingest_cpu_s": raw_floor_cpu, "raw_ingest_over_read_pass_cpu_min": raw_floor_ratio,
                             "png_encode_cpu_over_ingest_cpu_max": png_best_cpu_ratio,
                             "note": "sums of the unavoidable parts measured in this run, spread over the cores"},
            "ratios": {"png_encode_cpu_over_ingest_cpu": png_cpu_ratio, "raw_ingest_over_read_pass": raw_ratio, "raw_ingest_cpu_over_read_pass_cpu": raw_res["cpu_s"] / read_cpu, "png_throughput_over_encode_limit": png_ratio,
                       "peak_rss_long_over_short": mem_growth},
            "goals": {"raw_ingest_over_read_pass_max": 2.0, "png_throughput_over_encode_limit_min": 0.8,
                      "peak_rss_mb_max": 500},
            "command": " ".join([Path(sys.executable).name, "-m", "bench.ingest_throughput", *sys.argv[1:]]),
        }
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {out}")
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
