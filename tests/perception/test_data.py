"""Training scenes and rendered sets follow their seeds; labels are the renderer's boxes."""

from __future__ import annotations

import numpy as np

from toolkit.perception import data as D
from toolkit.perception.scenes import random_scene, random_view


def test_scenes_and_views_are_seeded():
    a, b = random_scene(42), random_scene(42)
    assert [(o.id, o.position) for o in a.objects] == [(o.id, o.position) for o in b.objects]
    assert [o.id for o in random_scene(43).objects] != [o.id for o in a.objects]
    assert any(o.parent_relation == "inside" for s in range(1, 6) for o in random_scene(s).objects)
    v1 = random_view(a, np.random.default_rng(3))
    v2 = random_view(a, np.random.default_rng(3))
    assert v1 == v2 and v1.target in a.by_id


def test_data_version_tracks_the_generator_parameters():
    assert D.TRAIN.version() != D.EVAL.version()
    assert D.SMOKE.version() == D.DataSpec(**{**D.SMOKE.__dict__}).version()
    assert D.TRAIN.scene_seed0 + D.TRAIN.scenes <= D.EVAL.scene_seed0  # held-out scenes never trained on


def test_smoke_set_labels_match_images(tmp_path):
    s = D.build(D.SMOKE_EVAL, tmp_path, quiet=True)
    assert len(s) == D.SMOKE_EVAL.scenes * D.SMOKE_EVAL.views_per_scene
    assert s.images.shape[1:] == (240, 320, 3) and s.depth.shape[1:] == (240, 320)
    lab = s.labels
    assert len(lab["cls"]) > 0
    assert np.all(lab["box"][:, 2] > lab["box"][:, 0]) and np.all(lab["pixels"] > 0)
    again = D.build(D.SMOKE_EVAL, tmp_path, quiet=True)  # cached: same files
    assert again.path == s.path and np.array_equal(np.asarray(again.images), np.asarray(s.images))
