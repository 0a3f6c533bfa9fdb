"""Property-based fuzzing of every input reader (issue 13): for damaged or odd input each reader
gives a valid result or the project's own error (an ``AptkError`` naming what and where), never
another exception and never a hang.

Inputs are real files (a short recording in each log format, a bundled world, a corpus entry, an
h2sl example, an ingested dataset's info.json, a RunConfig) mutated by Hypothesis: bytes flipped,
inserted or cut, or values of the parsed document replaced by values of other types. Each example
runs under a watchdog (``BOUND_S``); the example counts keep the whole file to about a minute.
"""

from __future__ import annotations

import json
import shutil
import signal
from contextlib import contextmanager
from pathlib import Path

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from toolkit.errors import AptkError  # noqa: E402

BOUND_S = 20  # no single example may run longer (a hang is a failure, not a slow test)
FAST = settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
SLOW = settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
H2SL = Path(__file__).resolve().parents[2] / ".." / "shared" / "fixtures" / "h2sl" / "example_corpus"


class Hang(Exception):
    pass


@contextmanager
def watchdog(seconds: int = BOUND_S):
    def ring(signum, frame):  # noqa: ARG001
        raise Hang(f"a reader ran past {seconds} s")

    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def clean_or_valid(fn, *args):
    """Run ``fn``: a result, or an AptkError; anything else (or a hang) fails the example."""
    with watchdog():
        try:
            return fn(*args)
        except AptkError as e:
            assert str(e).strip(), "an error without a message"
            return None


# -- mutations -------------------------------------------------------------------------------------
byte_edits = st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), min_size=1, max_size=8)
any_value = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-2**64, 2**64), st.floats(allow_nan=True, allow_infinity=True),
              st.text(max_size=20)),
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=8,
)


def mutate_bytes(data: bytes, edits, cut: float | None, head: int = 0) -> bytes:
    """Flip bytes (after the first ``head`` bytes, so the format is still recognised), then maybe cut."""
    b = bytearray(data)
    for where, value in edits:
        i = head + int(where * (len(b) - head - 1))
        b[i] = value
    if cut is not None:
        b = b[: max(head, int(cut * len(b)))]
    return bytes(b)


def _paths(obj, prefix=()):
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:6]):
            yield from _paths(v, prefix + (i,))


def mutate_doc(data, obj):
    """``obj`` (parsed JSON/YAML) with up to three values, at random paths, replaced by any values."""
    obj = json.loads(json.dumps(obj))
    paths = [p for p in _paths(obj) if p]
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        node = obj
        try:
            for k in path[:-1]:
                node = node[k]
            if data.draw(st.booleans()) and isinstance(node, dict):
                del node[path[-1]]
            else:
                node[path[-1]] = data.draw(any_value)
        except (KeyError, IndexError, TypeError):
            continue
    return obj


# -- the log readers -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_logs(tmp_path_factory):
    from toolkit.sim.record import record_run
    from toolkit.sim.world import load_world

    d = tmp_path_factory.mktemp("tiny")
    world = load_world("indoor-controlled")
    out = {}
    for fmt, name in (("ros1", "t.bag"), ("mcap", "t.mcap"), ("ros2-mcap", "t2")):
        record_run(world, d / name, fmt=fmt, width=32, height=24, duration_s=0.4, camera_hz=5.0, lidar_hz=5.0,
                   odom_hz=10.0, quiet=True)
        out[fmt] = d / name
    return out


def read_log(path: Path, salvage: bool):
    """Open a log and read every message of every topic, deserializing it with its own type."""
    from toolkit.ingest.logs import Run

    run = Run([path], salvage=salvage)
    n = 0
    for conn, _t, raw in run.messages(set(run.topics)):
        try:
            conn.deserializer()(raw)
        except AptkError:
            raise
        except Exception:  # noqa: BLE001 - a malformed message: ingest skips and counts it
            pass
        n += 1
    return n


@pytest.mark.parametrize("fmt", ["ros1", "mcap"])
@FAST
@given(edits=byte_edits, cut=st.one_of(st.none(), st.floats(0, 1)), salvage=st.booleans())
def test_fuzz_log_files(tiny_logs, tmp_path_factory, fmt, edits, cut, salvage):
    src = tiny_logs[fmt]
    p = tmp_path_factory.mktemp("f") / src.name
    p.write_bytes(mutate_bytes(src.read_bytes(), edits, cut, head=16))
    clean_or_valid(read_log, p, salvage)


@SLOW
@given(edits=byte_edits, cut=st.one_of(st.none(), st.floats(0, 1)))
def test_fuzz_ingest_end_to_end(tiny_logs, tmp_path_factory, edits, cut):
    """The whole ingest of a damaged bag with --salvage: a dataset or one clean error."""
    from toolkit.dataset.validate import validate
    from toolkit.ingest.core import IngestOptions, ingest

    d = tmp_path_factory.mktemp("e")
    p = d / "x.bag"
    p.write_bytes(mutate_bytes(tiny_logs["ros1"].read_bytes(), edits, cut, head=16))
    s = clean_or_valid(ingest, [p], d / "ds", IngestOptions(quiet=True, workers=1, salvage=True, allow_empty=True))
    if s is not None:
        assert isinstance(validate(d / "ds"), list)


@FAST
@given(data=st.data())
def test_fuzz_ros2_metadata(tiny_logs, tmp_path_factory, data):
    from toolkit.ingest.logs import open_file
    from toolkit.yamlpos import safe_load

    src = tiny_logs["ros2-mcap"]
    d = tmp_path_factory.mktemp("m") / "bag"
    shutil.copytree(src, d)
    text = (src / "metadata.yaml").read_text()
    if data.draw(st.booleans()):
        meta = mutate_doc(data, safe_load(text))
        (d / "metadata.yaml").write_text(json.dumps(meta, allow_nan=True))
    else:
        (d / "metadata.yaml").write_bytes(mutate_bytes(text.encode(), data.draw(byte_edits), data.draw(st.one_of(st.none(), st.floats(0, 1)))))
    clean_or_valid(lambda: [f.connections() for f in open_file(d)])


# -- worlds, corpus, h2sl, datasets, configs ------------------------------------------------------------
@FAST
@given(data=st.data())
def test_fuzz_world_yaml(data):
    from toolkit.sim.world import BUNDLED_DIR, parse_world_text
    from toolkit.yamlpos import safe_load

    text = (BUNDLED_DIR / data.draw(st.sampled_from(["indoor-controlled.yaml", "outdoor-exploratory.yaml"]))).read_text()
    if data.draw(st.booleans()):
        doc = json.dumps(mutate_doc(data, safe_load(text)), allow_nan=True)
    else:
        raw = mutate_bytes(text.encode(), data.draw(byte_edits), data.draw(st.one_of(st.none(), st.floats(0, 1))))
        doc = raw.decode("utf-8", "replace")
    w = clean_or_valid(parse_world_text, doc, "fuzz.yaml")
    if w is not None:
        w.relations()


@FAST
@given(data=st.data())
def test_fuzz_corpus_json(tmp_path_factory, data):
    from toolkit.nlu.corpus import BASE_DIR, load_entry
    from toolkit.nlu.validate import validate_corpus

    src = sorted(BASE_DIR.glob("*.json"))[data.draw(st.integers(0, 5))]
    d = tmp_path_factory.mktemp("c")
    p = d / src.name
    if data.draw(st.booleans()):
        p.write_text(json.dumps(mutate_doc(data, json.loads(src.read_text())), allow_nan=True))
    else:
        p.write_bytes(mutate_bytes(src.read_bytes(), data.draw(byte_edits), data.draw(st.one_of(st.none(), st.floats(0, 1)))))
    clean_or_valid(load_entry, p)
    rep = clean_or_valid(validate_corpus, d)
    assert rep is None or isinstance(rep["errors"], list)


@FAST
@given(data=st.data())
def test_fuzz_h2sl_xml(tmp_path_factory, data):
    if not H2SL.is_dir():
        pytest.skip(f"h2sl fixtures not found at {H2SL}")
    from toolkit.nlu.h2sl import read_h2sl

    src = sorted(H2SL.glob("*.xml"))[data.draw(st.integers(0, 3))]
    p = tmp_path_factory.mktemp("h") / src.name
    text = src.read_text()
    if data.draw(st.booleans()):  # attribute values replaced: ids, positions, phrase types
        import re

        spans = [m.span(1) for m in re.finditer(r'="([^"]*)"', text)]
        for _ in range(data.draw(st.integers(1, 3))):
            a, b = data.draw(st.sampled_from(spans))
            text = text[:a] + data.draw(st.text(alphabet="abc,.-019 e", max_size=6)) + text[b:]
            spans = [m.span(1) for m in re.finditer(r'="([^"]*)"', text)]
        p.write_text(text)
    else:
        p.write_bytes(mutate_bytes(text.encode(), data.draw(byte_edits), data.draw(st.one_of(st.none(), st.floats(0, 1)))))
    clean_or_valid(read_h2sl, p)


@FAST
@given(data=st.data())
def test_fuzz_dataset_info_json(dataset, tmp_path_factory, data):
    from toolkit.dataset import Dataset
    from toolkit.dataset.cli import info_lines
    from toolkit.dataset.validate import validate

    d = tmp_path_factory.mktemp("i") / "ds"
    shutil.copytree(dataset, d)
    p = d / "meta" / "info.json"
    if data.draw(st.booleans()):
        p.write_text(json.dumps(mutate_doc(data, json.loads(p.read_text())), allow_nan=True))
    else:
        p.write_bytes(mutate_bytes(p.read_bytes(), data.draw(byte_edits), data.draw(st.one_of(st.none(), st.floats(0, 1)))))
    with watchdog():
        assert isinstance(validate(d, decode=1), list)

    def use():
        ds = Dataset.open(d)
        info_lines(ds)
        for fr in ds.frames(0, 2):
            _ = (fr.rgb, fr.depth, fr.intrinsics)
        ds.world()
        ds.instructions()

    clean_or_valid(use)


@FAST
@given(data=st.data())
def test_fuzz_run_config(tmp_path_factory, data):
    from toolkit.config import RunConfig

    base = RunConfig().to_dict()
    d = mutate_doc(data, base) if data.draw(st.booleans()) else data.draw(st.dictionaries(st.sampled_from(sorted(base) + ["bogus"]), any_value, max_size=4))
    cfg = clean_or_valid(RunConfig.from_dict, d)
    if cfg is not None:
        assert RunConfig.from_dict(cfg.to_dict()) == cfg
    p = tmp_path_factory.mktemp("r") / "c.toml"
    p.write_bytes(mutate_bytes(b'mode = "ep"\nparticles = 20\nseed = 3\nmax_cycles = 100\n', data.draw(byte_edits), None))
    clean_or_valid(RunConfig.load, p)
