"""Tests of lfdkit.datasets: LASA, ds-opt reader, CSV/NPZ recordings, load_dataset."""

import hashlib
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

from lfdkit.core import Demonstration, DemoSet, TaskFrame
from lfdkit.datasets import (
    LASA_MULTI_MODELS,
    LASA_SINGLE_PATTERN,
    lasa_names,
    list_datasets,
    load_csv,
    load_dataset,
    load_dsopt,
    load_lasa,
    load_npz,
    save_csv,
    save_npz,
    save_recording,
)
from lfdkit.datasets.lasa import lasa_dir

DSOPT_DIR = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "dsopt"
CSHAPE = DSOPT_DIR / "3D_Cshape_bottom.mat"
needs_dsopt = pytest.mark.skipif(
    not CSHAPE.is_file(), reason=f"ds-opt test data not found at {CSHAPE} (shared/data/dsopt beside the repo)"
)


# ---- LASA ------------------------------------------------------------------------------------
def test_lasa_names_are_the_30_shipped_files():
    names = lasa_names()
    assert len(names) == 30
    assert names == sorted(names)
    assert set(LASA_MULTI_MODELS) == {f"Multi_Models_{i}" for i in range(1, 5)} <= set(names)
    assert sorted(p.stem for p in lasa_dir().glob("*.mat")) == names
    assert len(LASA_SINGLE_PATTERN) == 26
    assert not any(n.startswith("Multi_Models") for n in LASA_SINGLE_PATTERN)
    assert set(LASA_SINGLE_PATTERN) | set(LASA_MULTI_MODELS) == set(names)


def test_every_lasa_motion_has_7_demos_of_1000_2d_samples_ending_at_origin():
    for name in lasa_names():
        ds = load_lasa(name)
        assert ds.name == f"lasa:{name}" and ds.units == "mm" and ds.dt > 0
        assert len(ds) == 7 and ds.n_dims == 2 and ds.has_velocities
        for demo in ds:
            assert demo.x.shape == demo.xdot.shape == demo.xddot.shape == (1000, 2)
            assert np.all(np.diff(demo.t) > 0)
            np.testing.assert_allclose(demo.x[-1], 0.0, atol=1e-9)
        assert ds.meta["rebuilt_time"] == ()


def test_lasa_velocities_are_the_datasets_forward_differences():
    demo = load_lasa("Angle")[0]
    fd = np.diff(demo.x, axis=0) / np.diff(demo.t)[:, None]
    np.testing.assert_allclose(demo.xdot[:-1], fd, atol=1e-9)
    np.testing.assert_allclose(demo.t[1] - demo.t[0], load_lasa("Angle").meta["demo_dt"][0], rtol=1e-12)


def test_lasa_sets_are_cached_and_read_only():
    a = load_lasa("Angle")
    assert load_lasa("Angle") is a
    assert load_lasa("angle") is a  # unambiguous case-insensitive match
    with pytest.raises(ValueError, match="read-only"):
        a[0].x[0, 0] = 1.0


def test_unknown_lasa_name_lists_the_known_ones():
    with pytest.raises(ValueError, match=r"unknown LASA motion 'Circle'.*Angle.*Multi_Models_4.*heee"):
        load_dataset("lasa:Circle")


# ---- load_dataset / list_datasets --------------------------------------------------------------
def test_load_dataset_dispatches_lasa():
    assert load_dataset("lasa:Sine") is load_lasa("Sine")


@pytest.mark.parametrize("spec", ["Angle", "foo:bar", "data.txt", "", "dsopt:"])
def test_load_dataset_rejects_other_forms(spec):
    with pytest.raises(ValueError, match="lasa:NAME|dsopt"):
        load_dataset(spec)


def test_list_datasets_names_every_form():
    lines = list_datasets()
    text = "\n".join(lines)
    assert sum(line.strip().startswith("lasa:") for line in lines) == 30
    assert "lasa:Angle" in text and "7 demos x 1000 samples" in text
    assert "dsopt:PATH" in text and ".csv" in text and ".npz" in text


# ---- ds-opt ------------------------------------------------------------------------------------
@needs_dsopt
def test_dsopt_cshape_bottom():
    ds = load_dsopt(CSHAPE)
    assert ds.name == "dsopt:3D_Cshape_bottom" and ds.units == "m"
    assert len(ds) == 15 and ds.n_dims == 3 and ds.has_velocities
    lengths = [d.n_samples for d in ds]  # the README's "390-540, about 6,700" is approximate
    assert lengths[:3] == [489, 536, 390] and ds.n_samples == 6473
    assert ds.dt == 0.01 and ds.meta["dt_source"] == "default"
    # the file's velocities are consistent with its positions at about 100 Hz
    assert 0.008 < ds.meta["dt_estimate"] < 0.012
    assert load_dataset(f"dsopt:{CSHAPE}").n_samples == ds.n_samples
    assert load_dsopt(CSHAPE, dt=0.02).demos[0].t[1] == pytest.approx(0.02)


def _cell(arrays):
    cell = np.empty((1, len(arrays)), dtype=object)
    for i, a in enumerate(arrays):
        cell[0, i] = a
    return cell


def test_dsopt_reader_on_a_written_file(tmp_path):
    rng = np.random.default_rng(0)
    demos = [rng.normal(size=(4, 30)), rng.normal(size=(4, 25))]
    path = tmp_path / "two.mat"
    savemat(path, {"data": _cell(demos), "dt": 0.05})
    ds = load_dsopt(path)
    assert len(ds) == 2 and ds.n_dims == 2 and ds.dt == 0.05 and ds.units == ""
    np.testing.assert_array_equal(ds[1].x, demos[1][:2].T)
    np.testing.assert_array_equal(ds[1].xdot, demos[1][2:].T)
    np.testing.assert_allclose(ds[0].t, np.arange(30) * 0.05)


def test_dsopt_missing_file_names_the_path(tmp_path):
    missing = tmp_path / "nope.mat"
    with pytest.raises(FileNotFoundError, match="nope.mat"):
        load_dsopt(missing)


def test_dsopt_malformed_content(tmp_path):
    bad_rows = tmp_path / "odd.mat"
    savemat(bad_rows, {"data": _cell([np.zeros((3, 10))])})
    with pytest.raises(ValueError, match=r"cell 0 must be a 2D x N array"):
        load_dsopt(bad_rows)
    no_data = tmp_path / "nodata.mat"
    savemat(no_data, {"Data": np.zeros((4, 10))})
    with pytest.raises(ValueError, match="no variable 'data'.*'Data'"):
        load_dsopt(no_data)
    mixed = tmp_path / "mixed.mat"
    savemat(mixed, {"data": _cell([np.zeros((4, 10)), np.zeros((6, 10))])})
    with pytest.raises(ValueError, match="cell 1 has dimension 3, cell 0 has 2"):
        load_dsopt(mixed)
    text = tmp_path / "text.mat"
    text.write_text("not a mat file")
    with pytest.raises(ValueError, match="not a readable MATLAB"):
        load_dsopt(text)


# ---- recordings -------------------------------------------------------------------------------
def _random_set(rng, with_q=True):
    demos = []
    for n in (12, 9):
        q = rng.normal(size=(n, 4))
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        demos.append(
            Demonstration(
                t=np.cumsum(rng.uniform(0.01, 0.02, size=n)),
                x=rng.normal(size=(n, 3)),
                xdot=rng.normal(size=(n, 3)),
                xddot=rng.normal(size=(n, 3)),
                q=q if with_q else None,
            )
        )
    return DemoSet(tuple(demos), name="my skill", units="m", dt=0.015)


def _assert_same(a: DemoSet, b: DemoSet):
    assert (a.name, a.units, a.dt, len(a)) == (b.name, b.units, b.dt, len(b))
    for da, db in zip(a, b):
        for field in ("t", "x", "xdot", "xddot", "q"):
            va, vb = getattr(da, field), getattr(db, field)
            if va is None:
                assert vb is None, field
            else:
                np.testing.assert_array_equal(va, vb, err_msg=field)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_recording_round_trip_is_exact(tmp_path, suffix):
    rng = np.random.default_rng(1)
    for with_q in (True, False):
        ds = _random_set(rng, with_q)
        path = save_recording(ds, tmp_path / f"rec{int(with_q)}{suffix}")
        _assert_same(ds, load_dataset(str(path)))


def test_npz_round_trip_allows_per_demo_fields(tmp_path):
    ds = DemoSet((Demonstration(t=[0.0, 1.0], x=[[0.0], [1.0]], xdot=[[1.0], [1.0]]),
                  Demonstration(t=[0.0, 0.5, 1.0], x=[[2.0], [1.0], [0.0]])), name="mixed", units="rad")
    _assert_same(ds, load_npz(save_npz(ds, tmp_path / "mixed.npz")))
    with pytest.raises(ValueError, match="'xdot' in every demonstration or in none; demos \\[1\\]"):
        save_csv(ds, tmp_path / "mixed.csv")


def test_csv_layout_is_the_documented_one(tmp_path):
    ds = DemoSet((Demonstration(t=[0.0, 0.1], x=[[1.0, 2.0], [3.0, 4.0]], xdot=[[5.0, 6.0], [7.0, 8.0]]),),
                 name="n", units="mm", dt=0.1)
    path = save_csv(ds, tmp_path / "a.csv")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# lfdkit-csv 1 ")  # marks a file whose last line must be the trailer
    assert lines[1:4] == ["# name: n", "# units: mm", "# dt: 0.1"]
    assert lines[4] == "demo,t,x1,x2,xdot1,xdot2"
    assert lines[5] == "0,0.0,1.0,2.0,5.0,6.0"
    digest = hashlib.sha256("".join(line + "\n" for line in lines[:-1]).encode("utf-8")).hexdigest()
    assert lines[-1] == f"# lfdkit rows=2 sha256={digest}"


def test_handwritten_csv_groups_rows_by_demo_label(tmp_path):
    path = tmp_path / "hand.csv"
    path.write_text("# a comment\ndemo,t,x1\n7,0,1\n7,1,2\n3,0,5\n3,2,6\n\n")
    ds = load_csv(path)
    assert ds.name == "hand" and len(ds) == 2 and ds.dt == pytest.approx(1.5)
    np.testing.assert_array_equal(ds[0].x[:, 0], [1, 2])
    np.testing.assert_array_equal(ds[1].t, [0, 2])


@pytest.mark.parametrize(
    "content, match",
    [
        ("t,demo,x1\n0,0,1\n", "must start with 'demo,t'"),
        ("demo,t,y1\n0,0,1\n", "position columns x1..xD"),
        ("demo,t,x1,x2,xdot1\n0,0,1,2,3\n", "expected columns xdot1,xdot2"),
        ("demo,t,x1,speed\n0,0,1,2\n", "unexpected header columns"),
        ("demo,t,x1\n0,0,1\n0,0.5\n", "line 3: expected 3 values, got 2"),
        ("demo,t,x1\n0,0,abc\n", "'abc' is not a number"),
        ("demo,t,x1\n0,1,1\n0,0,2\n", "demo 0: t must be strictly increasing"),
        ("demo,t,x1\n0.5,0,1\n0.5,1,2\n", "integer labels"),
        ("demo,t,x1\n", "no data rows"),
        ("# only comments\n", "no header row"),
    ],
)
def test_malformed_csv(tmp_path, content, match):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(ValueError, match=match):
        load_csv(path)


def test_malformed_npz(tmp_path):
    gap = tmp_path / "gap.npz"
    np.savez(gap, demo_0_t=np.arange(3.0), demo_0_x=np.zeros((3, 1)), demo_2_t=np.arange(3.0),
             demo_2_x=np.zeros((3, 1)))
    with pytest.raises(ValueError, match="numbered 0..1 without gaps"):
        load_npz(gap)
    extra = tmp_path / "extra.npz"
    np.savez(extra, demo_0_t=np.arange(3.0), demo_0_x=np.zeros((3, 1)), weights=np.ones(2))
    with pytest.raises(ValueError, match="unexpected array 'weights'"):
        load_npz(extra)
    no_x = tmp_path / "nox.npz"
    np.savez(no_x, demo_0_t=np.arange(3.0))
    with pytest.raises(ValueError, match="demo 0 lacks demo_0_x"):
        load_npz(no_x)
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        load_dataset(str(tmp_path / "missing.npz"))


def test_recordings_refuse_task_frames(tmp_path):
    demo = Demonstration(t=[0.0, 1.0], x=[[0.0, 0.0], [1.0, 1.0]], frames=(TaskFrame(np.eye(2), np.zeros(2)),))
    with pytest.raises(ValueError, match="task frames"):
        save_npz(DemoSet((demo,)), tmp_path / "f.npz")


def test_lasa_round_trips_through_csv(tmp_path):
    ds = load_lasa("Angle").select([0, 1])
    back = load_csv(save_csv(ds, tmp_path / "angle.csv"))
    _assert_same(ds, back)


def test_reaching_spec_loads_synthetic_sets_and_rejects_unknown_actions():
    from lfdkit.datasets import load_dataset

    train = load_dataset("reaching:D")
    test = load_dataset("reaching:D:test")
    assert len(train) == 135 and len(test) == 50 and train.n_dims == 3
    with pytest.raises(ValueError, match=r"ACTION one of \['R', 'D', 'L'\]"):
        load_dataset("reaching:X")
    with pytest.raises(ValueError, match="train\\|test"):
        load_dataset("reaching:R:validation")
