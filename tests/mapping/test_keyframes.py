import numpy as np

from toolkit.mapping import MapConfig, SemanticMap
from toolkit.mapping.keyframes import KeyframeStore

from maphelpers import make_frame, make_obs


def test_store_is_bounded_and_spans_the_run():
    st = KeyframeStore(stride=2, capacity=10)
    for i in range(200):
        st.offer(make_frame(0.01 * i, 0, 0, i * 10**8, index=i), make_frame(0, 0, 0, 0).base_pose, frozenset())
    kept = [k.index for k in st]
    assert len(kept) <= 10
    assert kept[0] == 0 and kept[-1] > 150  # evenly thinned, not the first ten
    assert np.all(np.diff(kept) == st.stride)



def random_image_frame(seed: int):
    """A frame at the origin with random RGB and depth (a round trip must keep every pixel)."""
    rng = np.random.default_rng(seed)
    f = make_frame(0, 0, 0, 0, depth=rng.uniform(0.3, 4.0, (240, 320)).astype(np.float32))
    object.__setattr__(f, "rgb_source", rng.integers(0, 255, (240, 320, 3), dtype=np.uint8))
    f.__dict__.pop("rgb", None)
    return f

def test_images_round_trip_exactly():
    st = KeyframeStore(stride=1, capacity=4)
    f = random_image_frame(0)
    st.offer(f, f.base_pose, frozenset({"box"}))
    g = next(iter(st)).frame()
    assert np.array_equal(g.rgb, f.rgb)
    assert np.max(np.abs(g.depth - f.depth)) <= 0.0005 + 1e-6  # millimetres, as a RealSense publishes
    assert g.camera_pose == f.camera_pose and g.stamp_ns == f.stamp_ns


def test_lazy_sources_are_kept_as_references():
    st = KeyframeStore(stride=1, capacity=4)
    calls = []
    f = make_frame(0, 0, 0, 0)
    object.__setattr__(f, "rgb_source", lambda: calls.append(1) or np.zeros((240, 320, 3), np.uint8))
    st.offer(f, f.base_pose, frozenset())
    st.compress()  # the in-memory depth; the lazy RGB stays a reference, not read
    assert not calls and st.nbytes < 20_000
    assert next(iter(st)).frame().rgb.shape == (240, 320, 3)  # decoded on first access
    assert calls == [1]


def test_reanalysis_maps_new_classes_from_past_frames_and_is_timed():
    m = SemanticMap(MapConfig(particles=5, bounds=(-5, -5, 5, 5), keyframe_stride=2), np.random.default_rng(0))
    for t in range(10):
        f = make_frame(0.05 * t, 0, 0, t * 10**8, index=t)
        m.predict(f.base_pose, f.stamp_ns)
        m.observe(f, [make_obs("box", (2.0, 0.0, 0.17))], {"box"})
    assert {o.class_name for o in m.best().objects} == {"box"}
    seen = []

    def detect_and_lift(frame):
        seen.append(frame.index)
        return [make_obs("box", (2.0, 0.0, 0.17)), make_obs("mug", (2.0, 0.8, 0.05), stamp_ns=frame.stamp_ns)]

    spent = m.reanalyze(detect_and_lift, {"mug"})
    assert spent > 0
    assert seen == [0, 2, 4, 6, 8]  # the stored keyframes
    classes = sorted(o.class_name for o in m.best().objects)
    assert classes == ["box", "mug"]  # the box is not duplicated: only the new class is mapped
    seen.clear()
    m.reanalyze(detect_and_lift, {"mug"})
    assert seen == []  # already analysed for mugs


def test_the_newest_keyframe_waits_raw_until_compressed_and_reads_the_same_either_way():
    st = KeyframeStore(stride=1, capacity=4)
    f = random_image_frame(1)
    st.offer(f, f.base_pose, frozenset())
    kf = next(iter(st))
    assert kf.raw and st.nbytes == 320 * 240 * 5  # rgb8 and uint16 millimetres, not yet PNG
    before = kf.frame()
    assert st.compress() == 1 and not kf.raw and st.nbytes < 320 * 240 * 5 and st.compress() == 0
    after = kf.frame()
    assert np.array_equal(before.rgb, after.rgb) and np.array_equal(before.rgb, f.rgb)
    assert np.array_equal(before.depth, after.depth) and before.depth.dtype == after.depth.dtype == np.float32
    before.rgb[:] = 0  # a reader's copy: the keyframe is not changed through it
    assert np.array_equal(kf.frame().rgb, f.rgb)
    st.offer(make_frame(0, 0, 0, 1), f.base_pose, frozenset())  # the next offer compresses what waited
    assert [k.raw for k in st] == [False, True]
