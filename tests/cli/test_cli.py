"""The CLI sub-commands run end to end on LASA (small settings)."""

import json

import numpy as np
import pytest

import lfdkit
from lfdkit.cli.main import main


def test_datasets_lists_lasa(capsys):
    assert main(["datasets"]) == 0
    out = capsys.readouterr().out
    assert "Angle" in out and "dsopt:" in out


def test_unknown_dataset_lists_known(capsys):
    assert main(["show", "lasa:NoSuchShape", "--plot", "x.png"]) == 1
    err = capsys.readouterr().err
    assert "NoSuchShape" in err and "Angle" in err


def test_show_fit_rollout(tmp_path, capsys):
    png = tmp_path / "show.png"
    assert main(["show", "lasa:Angle", "--plot", str(png)]) == 0
    assert png.stat().st_size > 1000
    model_path = tmp_path / "angle.npz"
    args = ["fit", "gmr", "lasa:Angle", "--demos", "1,2,3,4", "--subsample", "4",
            "--components", "5", "--out", str(model_path)]
    assert main(args) == 0
    model = lfdkit.load(model_path)
    assert model.training_data_["demos"] == "1,2,3,4"
    assert model.velocity(np.zeros((3, 2))).shape == (3, 2)
    plot = tmp_path / "rollout.png"
    assert main(["rollout", str(model_path), "--plot", str(plot), "--steps", "300"]) == 0
    assert plot.stat().st_size > 1000
    out = capsys.readouterr().out
    assert "final distance to attractor" in out


def test_bad_demo_selection(capsys):
    assert main(["fit", "gmr", "lasa:Angle", "--demos", "0,9", "--out", "x.npz"]) == 1
    assert "--demos" in capsys.readouterr().err


def test_every_subcommand_has_help(capsys):
    for cmd in (["datasets"], ["show"], ["fit", "gmr"], ["rollout"], ["bench"], ["demo"]):
        with pytest.raises(SystemExit) as exc:
            main(cmd + ["--help"])
        assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def test_recognize_with_calibration_and_first_library(tmp_path, capsys):
    lib, first = [], []
    for shape in ("Angle", "Line", "CShape"):
        m = tmp_path / f"{shape}.npz"
        refine = ["--refine", "3", "--refine-horizon", "40"] if shape == "Angle" else []
        assert main(["fit", "cldmp", f"lasa:{shape}", "--demos", "1,2,3,4", "--stiffness", "10", "--hidden", "8",
                     "--train-subsample", "8", "--max-iter", "60", "--jobs", "1", *refine, "--out", str(m)]) == 0
        d = tmp_path / f"dmp_{shape}.npz"
        assert main(["fit", "dmp", f"lasa:{shape}", "--demos", "1,2,3,4", "--stiffness", "10", "--n-basis", "20",
                     "--multi", "optimization", "--out", str(d)]) == 0
        lib.append(str(m))
        first.append(f"{shape}={d}")
    angle = lfdkit.load(lib[0])
    assert (angle.refine.max_iter, angle.refine.horizon) == (3, 40) and len(angle.refine_loss_history_) >= 2
    assert lfdkit.load(lib[1]).refine is None
    capsys.readouterr()
    args = ["recognize", "--library", *lib, "--observed", "lasa:CShape", "--demos", "5,6,7", "--subsample", "10",
            "--predictive", "10", "--calibrate", "Angle=lasa:Angle", "Line=lasa:Line", "CShape=lasa:CShape",
            "--calibrate-demos", "1,2,3,4", "--calibrate-subsample", "10", "--first-weight", "0.5",
            "--log-margin", "2.5", "--shrinkage", "0.25", "--first-library", *first]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "calibrated on 12 demonstrations" in out
    lines = [ln for ln in out.splitlines() if ln.startswith("demo ")]
    assert [ln.split(":")[0] for ln in lines] == ["demo 5", "demo 6", "demo 7"]
    assert all("CShape -> origin" in ln and "decided" in ln for ln in lines)
    # options of the predictive rule without the data they need are refused before any work
    assert main(["recognize", "--library", *lib, "--observed", "lasa:CShape", "--predictive", "10",
                 "--first-weight", "0.5", "--sigma", "1.0"]) == 1
    assert "--calibrate" in capsys.readouterr().err
    assert main(["recognize", "--library", *lib, "--observed", "lasa:CShape", "--predictive", "10",
                 "--calibrate", "Jump=lasa:Angle"]) == 1
    assert "Jump=lasa:Angle" in capsys.readouterr().err


def test_every_failure_is_one_line_with_status_1(tmp_path, capsys):
    bare = tmp_path / "bare.npz"
    np.save(tmp_path / "bare.npy", np.zeros(3))
    (tmp_path / "bare.npy").rename(bare)
    assert main(["rollout", str(bare)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("lfdkit: error: ") and err.count("\n") == 1 and "Traceback" not in err


def test_fit_refuses_bad_outputs_before_any_work(tmp_path, capsys):
    from lfdkit.datasets import load_lasa, save_recording

    rec = tmp_path / "rec.npz"
    save_recording(load_lasa("Angle").select([0]).subsample(50), rec)
    before = rec.read_bytes()
    assert main(["fit", "gmr", str(rec), "--components", "1", "--out", str(rec)]) == 1
    assert "input" in capsys.readouterr().err and rec.read_bytes() == before
    folder = tmp_path / "models"
    folder.mkdir()
    assert main(["fit", "gmr", "lasa:Angle", "--out", str(folder)]) == 1
    assert "folder" in capsys.readouterr().err and not (tmp_path / "models.npz").exists()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["fit", "gmr", "lasa:Angle", "--out", str(blocker / "m.npz")]) == 1
    assert "not a folder" in capsys.readouterr().err
    assert main(["fit", "gmr", "lasa:Angle", "--out", "/dev/null"]) == 1
    assert "regular file" in capsys.readouterr().err


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(ValueError):
        main(["--debug", "show", "lasa:NoSuchShape", "--plot", str(tmp_path / "x.png")])


@pytest.mark.parametrize("bad", [["--dt", "0"], ["--dt", "nan"], ["--steps", "0"], ["--steps", "1000000000000"]])
def test_rollout_numbers_are_checked_when_parsed(bad, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["rollout", "model.npz", *bad])
    assert exc.value.code == 2 and bad[0] in capsys.readouterr().err


def test_subsample_must_be_positive(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["show", "lasa:Angle", "--plot", "x.png", "--subsample", "0"])
    assert exc.value.code == 2 and "--subsample" in capsys.readouterr().err


def test_frames_on_a_model_that_is_not_a_tpgmm_is_a_message(tmp_path, capsys):
    model = tmp_path / "g.npz"
    assert main(["fit", "gmr", "lasa:Angle", "--subsample", "20", "--components", "2", "--out", str(model)]) == 0
    capsys.readouterr()
    assert main(["rollout", str(model), "--frames", "move:30,0,0"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("lfdkit: error: --frames") and "GMRDS" in err and err.count("\n") == 1


def test_a_full_disk_is_one_line_and_keeps_the_old_model(tmp_path):
    """EFBIG from a file-size limit (as a full disk would): one line, status 1, the previous file intact."""
    import subprocess
    import sys

    model = tmp_path / "m.npz"
    assert main(["fit", "gmr", "lasa:Angle", "--subsample", "20", "--components", "2", "--out", str(model)]) == 0
    before = model.read_bytes()
    code = ("import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
            "resource.setrlimit(resource.RLIMIT_FSIZE, (2048, 2048)); "
            "from lfdkit.cli.main import main; sys.exit(main(sys.argv[1:]))")
    out = subprocess.run([sys.executable, "-c", code, "fit", "gmr", "lasa:Angle", "--components", "6",
                          "--out", str(model)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 1, out.stderr
    assert out.stderr.startswith("lfdkit: error: ") and out.stderr.count("\n") == 1 and "Traceback" not in out.stderr
    assert "large" in out.stderr.lower() or "space" in out.stderr.lower()
    assert model.read_bytes() == before and not list(tmp_path.glob(".m.npz.*"))


@pytest.mark.parametrize("cmd", [["fit", "seds", "lasa:Angle", "--max-iter", "-1"],
                                 ["fit", "cldmp", "lasa:Angle", "--refine", "-2"],
                                 ["fit", "gmr", "lasa:Angle", "--n-init", "0"]])
def test_fit_numbers_are_checked_when_parsed(cmd, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(cmd + ["--out", str(tmp_path / "m.npz")])
    assert exc.value.code == 2 and cmd[-2] in capsys.readouterr().err
