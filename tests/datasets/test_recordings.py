"""Recordings that detect their own damage: CSV trailer, BOM, decode errors, quaternion option, size caps."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

from lfdkit.core import Demonstration, DemoSet
from lfdkit.datasets import load_dataset, load_demos, load_dsopt
from lfdkit.datasets.recordings import (
    DATA_MAX_BYTES,
    load_csv,
    load_npz,
    load_recording,
    save_csv,
    save_npz,
)


def _set(n_demos: int = 4, n: int = 6, q: np.ndarray | None = None) -> DemoSet:
    rng = np.random.default_rng(0)
    demos = tuple(
        Demonstration(t=np.arange(n) * 0.1, x=rng.normal(size=(n, 2)), q=q) for _ in range(n_demos)
    )
    return DemoSet(demos, name="s", units="m", dt=0.1)


# --- truncation and edits ------------------------------------------------------------------------
def test_a_csv_written_by_lfdkit_and_cut_at_any_line_boundary_is_refused(tmp_path):
    path = save_csv(_set(), tmp_path / "rec.csv")
    lines = path.read_text().splitlines(keepends=True)
    cut = tmp_path / "cut.csv"
    for keep in range(1, len(lines)):
        cut.write_text("".join(lines[:keep]))
        with pytest.raises(ValueError, match=r"cut\.csv: .*(cut short|truncated)"):
            load_csv(cut)


def test_an_edited_csv_fails_its_checksum_and_loads_once_the_marks_are_removed(tmp_path):
    path = save_csv(_set(), tmp_path / "rec.csv")
    lines = path.read_text().splitlines(keepends=True)
    fields = lines[6].split(",")
    fields[2] = "123.0"
    lines[6] = ",".join(fields)
    path.write_text("".join(lines))
    with pytest.raises(ValueError, match=r"rec\.csv: SHA-256 mismatch"):
        load_csv(path)
    path.write_text("".join(lines[1:-1]))  # what the message tells the user to do
    assert load_csv(path)[0].x[1, 0] == 123.0


def test_appended_rows_are_refused(tmp_path):
    path = save_csv(_set(), tmp_path / "rec.csv")
    path.write_text(path.read_text() + "0,9.0,1.0,2.0\n")
    with pytest.raises(ValueError, match="cut short .* or had lines added"):
        load_csv(path)


def test_line_endings_do_not_matter_and_foreign_csvs_load_without_a_trailer(tmp_path):
    ds = _set()
    path = save_csv(ds, tmp_path / "rec.csv")
    path.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
    np.testing.assert_array_equal(load_csv(path)[3].x, ds[3].x)
    foreign = tmp_path / "foreign.csv"
    foreign.write_text("demo,t,x1\n0,0,1\n0,1,2\n")
    assert len(load_csv(foreign)) == 1


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbfdemo,t,x1\r\n0,0,1\r\n0,1,2\r\n")
    np.testing.assert_array_equal(load_csv(path)[0].x[:, 0], [1, 2])
    written = save_csv(_set(), tmp_path / "rec.csv")
    written.write_bytes(b"\xef\xbb\xbf" + written.read_bytes())  # an editor that adds a BOM keeps the checksum
    assert len(load_csv(written)) == 4


def test_decode_errors_name_the_file(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes("# name: caf\xe9\ndemo,t,x1\n0,0,1\n0,1,2\n".encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin\.csv: not UTF-8 text \(byte 0xe9 at offset 11"):
        load_csv(path)


def test_nul_bytes_and_infinite_labels_are_value_errors(tmp_path):
    path = tmp_path / "nul.csv"
    path.write_bytes(b"demo,t,x1\n0,0,1\x00\n0,1,2\n")
    with pytest.raises(ValueError, match=r"nul\.csv, line 2"):
        load_csv(path)
    path.write_text("demo,t,x1\ninf,0,1\ninf,1,2\n")
    with pytest.raises(ValueError, match="integer labels, got inf"):
        load_csv(path)


def test_a_cut_npz_recording_is_refused(tmp_path):
    path = save_npz(_set(), tmp_path / "rec.npz")
    data = path.read_bytes()
    for keep in (0.3, 0.7, 0.99):
        path.write_bytes(data[: int(len(data) * keep)])
        with pytest.raises(ValueError, match=r"rec\.npz is not a readable \.npz archive"):
            load_npz(path)


# --- quaternions ------------------------------------------------------------------------------
def _rounded_quaternions(n: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    q = rng.normal(size=(n, 4))
    return np.round(q / np.linalg.norm(q, axis=1, keepdims=True), 4)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_quaternions_written_to_4_decimals_need_the_explicit_option(tmp_path, suffix):
    q = _rounded_quaternions(6)
    path = tmp_path / f"rec{suffix}"
    if suffix == ".csv":
        rows = "".join(f"0,{i},{i},{','.join(map(str, q[i]))}\n" for i in range(6))
        path.write_text("demo,t,x1,qw,qx,qy,qz\n" + rows)
    else:
        np.savez(path, demo_0_t=np.arange(6.0), demo_0_x=np.arange(6.0)[:, None], demo_0_q=q)
    with pytest.raises(ValueError, match=r"demo 0: q must hold unit quaternions .* normalize_quaternions=True"):
        load_recording(path)
    for ds in (
        load_recording(path, normalize_quaternions=True),
        load_dataset(str(path), normalize_quaternions=True),
        load_demos(str(path), "1", normalize_quaternions=True),
    ):
        np.testing.assert_allclose(np.linalg.norm(ds[0].q, axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(ds[0].q, q, atol=2e-4)


def test_quaternions_far_from_unit_are_refused_even_with_the_option(tmp_path):
    path = tmp_path / "far.npz"
    q = _rounded_quaternions(6)
    q[2] *= 1.5
    np.savez(path, demo_0_t=np.arange(6.0), demo_0_x=np.arange(6.0)[:, None], demo_0_q=q)
    with pytest.raises(ValueError, match=r"\|q\[2\]\| = 1\.4999.* too far from 1"):
        load_npz(path, normalize_quaternions=True)
    with pytest.raises(ValueError, match="must hold unit quaternions") as info:
        load_npz(path)
    assert "normalize_quaternions" not in str(info.value)  # the option would not help, so it is not offered


# --- memory caps --------------------------------------------------------------------------------
def test_csv_memory_is_estimated_before_parsing(tmp_path):
    path = save_csv(_set(4, 50), tmp_path / "rec.csv")  # 200 rows + 6 other lines, 4 columns
    with pytest.raises(ValueError, match=r"rec\.csv: about 206 lines x 4 columns x 8 bytes = 6,592 bytes, over the limit of 6,000"):
        load_csv(path, max_bytes=6000)
    assert len(load_csv(path, max_bytes=6592)) == 4
    assert DATA_MAX_BYTES == 2**28


def test_npz_memory_is_checked_from_the_headers_before_allocation(tmp_path):
    path = save_npz(_set(4, 50), tmp_path / "rec.npz")
    with pytest.raises(ValueError, match=r"rec\.npz: array .* over the limit of 1,000 bytes .*pass max_bytes="):
        load_npz(path, max_bytes=1000)
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (10**11, 2)})
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("demo_9_x.npy", buf.getvalue())
    with pytest.raises(ValueError, match=r"array 'demo_9_x' of shape \(100000000000, 2\) .* over the limit"):
        load_npz(path)


def test_a_bare_npy_renamed_npz_is_a_value_error(tmp_path):
    path = tmp_path / "array.npz"
    with open(path, "wb") as fh:
        np.save(fh, np.arange(6.0))
    with pytest.raises(ValueError, match=r"array\.npz holds a single array, not an \.npz archive"):
        load_npz(path)


def test_dsopt_file_size_is_capped(tmp_path):
    path = tmp_path / "d.mat"
    savemat(path, {"data": np.zeros((4, 3))})
    with pytest.raises(ValueError, match=r"d\.mat: .* bytes, over the limit of 10 bytes for a ds-opt file"):
        load_dsopt(path, max_bytes=10)


# --- --demos messages -------------------------------------------------------------------------
@pytest.mark.parametrize(
    "demos, match",
    [
        (",", r"--demos has an empty entry in ','; give 1-based indices in 1\.\.7"),
        ("1,,2", r"empty entry in '1,,2'; give 1-based indices in 1\.\.7"),
        ("0", r"--demos 0 out of range: give 1-based indices in 1\.\.7"),
        ("3,8", r"--demos 8 out of range: give 1-based indices in 1\.\.7"),
        ("a", r"--demos must be 1-based indices in 1\.\.7"),
    ],
)
def test_demos_messages_are_1_based_and_name_the_range(demos, match):
    with pytest.raises(ValueError, match=match):
        load_demos("lasa:Angle", demos)
    assert len(load_demos("lasa:Angle", "7,1")) == 2


def test_saves_keep_no_temporary_files(tmp_path: Path):
    save_csv(_set(), tmp_path / "a.csv")
    save_csv(_set(2), tmp_path / "a.csv")
    save_npz(_set(), tmp_path / "a.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "a.npz"]


def test_a_folder_or_pipe_is_not_a_recording(tmp_path):
    import os

    os.mkfifo(tmp_path / "pipe.csv")
    (tmp_path / "dir.npz").mkdir()
    for name in ("pipe.csv", "dir.npz"):
        with pytest.raises(ValueError, match="is not a regular file"):
            load_recording(tmp_path / name)
