import json

import numpy as np
import pytest

from lfdkit.datasets.mocap import (
    DEEPMIMIC_JOINTS,
    DEEPMIMIC_TO_Z_UP,
    deepmimic_clip_names,
    load_deepmimic_clip,
    parse_deepmimic_frames,
    resample_clip,
)


def test_clip_names_include_walk_and_turns():
    names = deepmimic_clip_names()
    for n in ("walk", "run", "turn_left0", "turn_right0", "walk_forward"):
        assert n in names


def test_walk_clip_layout():
    clip = load_deepmimic_clip("walk")
    assert clip.loop and clip.n_frames == 38  # the zero-duration wrap frame is dropped
    assert clip.frame_dt == pytest.approx(1 / 30, rel=1e-3)
    assert clip.root_pos.shape == (38, 3) and clip.root_rot.shape == (38, 4)
    assert set(clip.joints) == {n for n, _ in DEEPMIMIC_JOINTS}
    for name, width in DEEPMIMIC_JOINTS:
        q = clip.joints[name]
        if width == 4:
            assert q.shape == (38, 4)
            np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
            assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0)  # sign-continuous
        else:
            assert q.shape == (38,)
    # y-up clip: the pelvis is ~0.85 m high and walks along +x
    assert 0.8 < clip.root_pos[:, 1].mean() < 0.9
    assert clip.root_pos[-1, 0] - clip.root_pos[0, 0] > 1.0


def test_axis_change_is_a_rotation():
    C = DEEPMIMIC_TO_Z_UP
    np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(C) == pytest.approx(1.0)
    np.testing.assert_allclose(C @ [0, 1, 0], [0, 0, 1])  # y-up -> z-up


def test_nan_frames_are_dropped_with_a_warning():
    from lfdkit.datasets.mocap import deepmimic_clip_path

    frames = np.asarray(json.loads(deepmimic_clip_path("walk").read_text())["Frames"], dtype=float)[:20]
    frames[5, 10] = np.nan
    with pytest.warns(UserWarning, match="NaN"):
        clip = parse_deepmimic_frames(frames, "walk-nan")
    assert clip.n_frames == 19 and clip.dropped_frames == (5,)


def test_bad_frames_raise():
    with pytest.raises(ValueError, match=r"shape \(T, 44\)"):
        parse_deepmimic_frames(np.zeros((10, 43)))
    with pytest.raises(ValueError, match="unknown motion clip"):
        load_deepmimic_clip("no_such_clip")


def test_resample_keeps_samples_at_original_times():
    clip = load_deepmimic_clip("walk")
    half = resample_clip(clip, clip.frame_dt / 2)
    assert half.n_frames == 2 * clip.n_frames
    np.testing.assert_allclose(half.joints["right_knee"][::2], clip.joints["right_knee"], atol=1e-12)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", half.joints["left_hip"][::2], clip.joints["left_hip"])), 1.0, atol=1e-9)
    np.testing.assert_allclose(half.root_pos[::2], clip.root_pos, atol=1e-12)


def test_human_leg_kinematics_and_lateral_sway():
    from lfdkit.datasets.mocap import deepmimic_leg_positions, lateral_sway

    clip = load_deepmimic_clip("walk")
    legs = deepmimic_leg_positions(clip)
    for side in ("left", "right"):
        thigh = np.linalg.norm(legs[side]["knee"] - legs[side]["hip"], axis=1)
        np.testing.assert_allclose(thigh, 0.4215, atol=1e-9)
        assert 0.03 < legs[side]["ankle"][:, 2].min() < 0.08  # ankles just above the floor
    assert np.all(legs["left"]["hip"][:, 1] > legs["right"]["hip"][:, 1])  # left is +y
    u, left_stance, w = lateral_sway(clip)
    assert 0.03 < w < 0.045  # the clip's feet tread ~7.5 cm apart
    assert u.shape == (38,) and np.all(np.abs(u) < 1.0)
    # the pelvis leans towards the stance foot: u < 0 on the right foot, u > 0 on the left, on average
    assert u[~left_stance].mean() < -0.2 and u[left_stance].mean() > 0.2


@pytest.mark.parametrize(
    "text, match",
    [
        ("[" * 100_000, "JSON nested 100000 deep"),
        ("42", "a JSON object with a 'Frames' list, got a JSON int"),
        ('{"Frames": [[1, 2], [3]]}', "'Frames' must be a list of equally long lists of numbers"),
        ('{"Frames": [1, 2, 3], "Loop": "wrap"}', r"'Frames' must have shape \(T, 44\), got shape \(3,\)"),
        ('{"Frames": [{"a": 1}]}', "'Frames' must be a list of equally long lists of numbers"),
    ],
)
def test_malformed_motion_files_are_value_errors_naming_the_file(tmp_path, text, match):
    path = tmp_path / "clip.txt"
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as info:
        load_deepmimic_clip(str(path))
    assert "clip.txt" in str(info.value)


def test_motion_files_are_size_capped_and_decode_errors_name_the_file(tmp_path):
    path = tmp_path / "clip.txt"
    path.write_text(json.dumps({"Frames": [[0.1] * 44] * 3}))
    with pytest.raises(ValueError, match=r"clip\.txt: .* bytes, over the limit of 100 bytes"):
        load_deepmimic_clip(str(path), max_bytes=100)
    path.write_bytes(b'{"Frames": "\xff"}')
    with pytest.raises(ValueError, match=r"clip\.txt is not a DeepMimic JSON motion file \(not UTF-8"):
        load_deepmimic_clip(str(path))
