"""Writing files so that nothing is lost: atomic_write, and every lfdkit writer going through it.

The two process tests use real processes and a real file-size limit (no mocks): a save that fails
part-way must leave the previous file intact, and concurrent writers and a reader must never see a
partial file.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from lfdkit.core.files import ArchiveError, atomic_write, read_npz
from lfdkit.core.serialization import load_model, register_model, save_model

FILES_MODEL = "_TestOnlyFilesModel_test_files"


@register_model(FILES_MODEL)
class FilesModel:
    """A model of one labelled array (the same class is registered in the subprocess below)."""

    def __init__(self, label: str, weights: np.ndarray):
        self.label, self.weights = label, weights

    def to_dict(self):
        return {"label": self.label}, {"weights": self.weights}

    @classmethod
    def from_dict(cls, params, arrays):
        return cls(params["label"], arrays["weights"])


# --- atomic_write ---------------------------------------------------------------------------
def test_atomic_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with atomic_write(target, "w") as fh:
        fh.write("new")
        assert target.read_text() == "old"  # nothing visible before the block ends
    assert target.read_text() == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_atomic_write_keeps_the_old_file_when_the_block_raises(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_write(target) as fh:
            fh.write(b"partial")
            raise RuntimeError("boom")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin"]


def test_atomic_write_refuses_other_modes(tmp_path):
    with pytest.raises(ValueError, match="mode must be 'wb' or 'w'"):
        with atomic_write(tmp_path / "x", "a"):
            pass


# --- read_npz ---------------------------------------------------------------------------------
def test_read_npz_round_trip_and_fortran_order(tmp_path):
    a = np.asfortranarray(np.arange(12.0).reshape(3, 4))
    path = tmp_path / "a.npz"
    np.savez(path, a=a, b=np.array("text"), c=np.zeros((0, 3)))
    got = read_npz(path, max_bytes=10_000)
    np.testing.assert_array_equal(got["a"], a)
    assert got["b"].item() == "text" and got["c"].shape == (0, 3)
    with pytest.raises(ArchiveError, match="over the limit of 95 bytes"):
        read_npz(path, max_bytes=95)


# --- a save that fails part-way ---------------------------------------------------------------
CHILD = textwrap.dedent(
    """
    import json, resource, signal, sys
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from lfdkit.core.demonstration import Demonstration, DemoSet
    from lfdkit.core.serialization import register_model, save_model
    from lfdkit.datasets.recordings import save_csv, save_npz
    from lfdkit.viz.figures import save_figure

    @register_model("{name}")
    class FilesModel:
        def __init__(self, label, weights):
            self.label, self.weights = label, weights
        def to_dict(self):
            return {{"label": self.label}}, {{"weights": self.weights}}

    folder = sys.argv[1]
    big = np.random.default_rng(1).normal(size=(20000, 3))
    demos = DemoSet((Demonstration(t=np.arange(20000.0), x=big),))
    fig = plt.figure()
    fig.gca().plot(big[:2000, 0], big[:2000, 1], ".")
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
    resource.setrlimit(resource.RLIMIT_FSIZE, (16384, 16384))
    outcome = {{}}
    for name, save in [
        ("model.npz", lambda p: save_model(FilesModel("new", big), p)),
        ("rec.csv", lambda p: save_csv(demos, p)),
        ("rec.npz", lambda p: save_npz(demos, p)),
        ("fig.png", lambda p: save_figure(fig, p)),
    ]:
        try:
            save(folder + "/" + name)
            outcome[name] = "saved"
        except OSError as exc:
            outcome[name] = type(exc).__name__
    print(json.dumps(outcome))
    """
)


def test_a_save_that_fails_part_way_keeps_the_previous_file(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lfdkit.core.demonstration import Demonstration, DemoSet
    from lfdkit.datasets.recordings import load_csv, load_npz, save_csv, save_npz
    from lfdkit.viz.figures import save_figure

    rng = np.random.default_rng(0)
    old_weights = rng.normal(size=(4000, 2))  # 64 kB: every previous file is over the child's limit
    save_model(FilesModel("old", old_weights), tmp_path / "model.npz")
    old_demos = DemoSet((Demonstration(t=np.arange(1500.0), x=rng.normal(size=(1500, 2))),), name="old")
    save_csv(old_demos, tmp_path / "rec.csv")
    save_npz(old_demos, tmp_path / "rec.npz")
    fig = plt.figure()
    fig.gca().plot(rng.normal(size=3000), ".")
    save_figure(fig, tmp_path / "fig.png")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert min(len(b) for b in before.values()) > 16384

    run = subprocess.run(
        [sys.executable, "-c", CHILD.format(name=FILES_MODEL), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )
    assert run.returncode == 0, run.stderr
    outcome = json.loads(run.stdout.strip().splitlines()[-1])
    assert all(v != "saved" for v in outcome.values()), outcome  # every save hit the size limit
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert after == before  # same files, same bytes, no temporary left behind
    back = load_model(tmp_path / "model.npz")
    assert back.label == "old"
    np.testing.assert_array_equal(back.weights, old_weights)
    np.testing.assert_array_equal(load_csv(tmp_path / "rec.csv")[0].x, old_demos[0].x)
    np.testing.assert_array_equal(load_npz(tmp_path / "rec.npz")[0].x, old_demos[0].x)


# --- concurrent writers and a reader ------------------------------------------------------------
N_TRIALS = 12
SHAPE = (60000, 4)  # 1.9 MB per file, so that writes overlap


def _weights(label: str) -> np.ndarray:
    return np.random.default_rng(ord(label)).normal(size=SHAPE)


def _writer(label, path, barrier, bad_after_trial):
    model = FilesModel(label, _weights(label))
    expected = {k: _weights(k) for k in "AB"}
    for _ in range(N_TRIALS):
        barrier.wait()
        save_model(model, path)
        barrier.wait()
        if label == "A":  # both writers are done: the file is one of the two, complete
            try:
                back = load_model(path)
                ok = back.label in expected and np.array_equal(back.weights, expected[back.label])
            except Exception:
                ok = False
            if not ok:
                with bad_after_trial.get_lock():
                    bad_after_trial.value += 1
        barrier.wait()


def _reader(path, stop, loads, failures):
    while not stop.is_set():
        try:
            load_model(path)
        except Exception:
            with failures.get_lock():
                failures.value += 1
        with loads.get_lock():
            loads.value += 1


def test_concurrent_saves_leave_one_complete_file_and_readers_never_fail(tmp_path):
    path = tmp_path / "shared.npz"
    save_model(FilesModel("A", _weights("A")), path)
    ctx = multiprocessing.get_context("fork")
    barrier = ctx.Barrier(2)
    stop = ctx.Event()
    bad, loads, failures = ctx.Value("i", 0), ctx.Value("i", 0), ctx.Value("i", 0)
    reader = ctx.Process(target=_reader, args=(path, stop, loads, failures))
    writers = [ctx.Process(target=_writer, args=(k, path, barrier, bad)) for k in "AB"]
    reader.start()
    for w in writers:
        w.start()
    for w in writers:
        w.join(timeout=60)
    stop.set()
    reader.join(timeout=60)
    assert all(w.exitcode == 0 for w in writers) and reader.exitcode == 0
    assert bad.value == 0, f"{bad.value} of {N_TRIALS} trials left a damaged file"
    assert loads.value > 0
    assert failures.value == 0, f"{failures.value} of {loads.value} concurrent loads failed"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["shared.npz"]


def test_save_figure_refuses_an_unknown_format_before_touching_the_file(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from lfdkit.viz.figures import save_figure

    target = tmp_path / "fig.xyz"
    target.write_bytes(b"keep me")
    with pytest.raises(ValueError, match=r"cannot save a figure as '\.xyz'; use one of .*'png'"):
        save_figure(Figure(), target)
    assert target.read_bytes() == b"keep me"
    out = save_figure(Figure(), tmp_path / "fig")
    assert out.name == "fig.png" and out.read_bytes()[:4] == b"\x89PNG"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png", "fig.xyz"]


def test_every_writer_checks_its_output_path_first(tmp_path):
    from matplotlib.figure import Figure

    from lfdkit.core.demonstration import Demonstration, DemoSet
    from lfdkit.core.files import OutputPathError
    from lfdkit.datasets.recordings import save_csv, save_npz
    from lfdkit.viz.figures import save_figure

    folder = tmp_path / "out"
    folder.mkdir()
    demos = DemoSet((Demonstration(t=[0.0, 1.0], x=[[0.0], [1.0]]),))
    model = FilesModel("x", np.zeros(2))
    with pytest.raises(OutputPathError, match="is a folder"):
        save_model(model, folder)  # it used to write out.npz beside the folder
    with pytest.raises(OutputPathError, match="not a regular file"):
        save_model(model, "/dev/null")  # it used to write /dev/null.npz
    for save, obj in ((save_csv, demos), (save_npz, demos), (save_figure, Figure())):
        with pytest.raises(OutputPathError, match="is a folder"):
            save(obj, folder)
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        save_csv(demos, blocker / "sub" / "rec.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "out"] and not list(folder.iterdir())
