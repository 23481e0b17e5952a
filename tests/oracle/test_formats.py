"""Input formats against independent writers (issue 25).

Every fixture is written here, at test time, by a library that is not
gearscope (scipy.io.savemat and scipy.io.wavfile, h5py, nptdms, pyarrow;
versions pinned in requirements.txt), then read back through the gearscope
CLI (`gearscope inspect ... --out col.npy`, the reader `detect`, `baseline`
and `calibrate` use) and compared with what was written, exactly. Each
format also has a truncated and a corrupt file: one sentence on stderr,
a non-zero exit, never a panic.
"""
import json

import numpy as np
import pytest

N = 3001
FS = 25600.0


def signal(seed, n=N, k=None):
    rng = np.random.default_rng(seed)
    shape = (n,) if k is None else (n, k)
    return rng.standard_normal(shape)


def inspect(run_cli, tmp_path, path, *opts):
    out = tmp_path / "col.npy"
    proc = run_cli("inspect", path, *opts, "--out", out)
    return json.loads(proc.stdout), np.load(out)


def refused(run_cli, path, *opts):
    proc = run_cli("inspect", path, *opts, check=False)
    err = proc.stderr.strip()
    assert proc.returncode != 0, proc.stdout
    assert "panicked" not in err and "RUST_BACKTRACE" not in err, err
    assert err.startswith("error: ") and "\n" not in err, err
    return err


def damaged(path, tmp_path, corrupt_at):
    """A truncated copy (the first half) and a copy with 16 bytes of
    structure overwritten at `corrupt_at` (an offset, or a negative offset
    from the end)."""
    data = path.read_bytes()
    trunc = tmp_path / ("trunc" + path.suffix)
    trunc.write_bytes(data[: len(data) // 2])
    bad = bytearray(data)
    at = corrupt_at if corrupt_at >= 0 else len(data) + corrupt_at
    bad[at : at + 16] = b"\xa5" * 16
    corrupt = tmp_path / ("corrupt" + path.suffix)
    corrupt.write_bytes(bytes(bad))
    return trunc, corrupt


# --- MATLAB level 5 (scipy.io.savemat) ---------------------------------------


@pytest.mark.parametrize("compress", [False, True])
def test_mat5_variables_round_trip(run_cli, tmp_path, compress):
    from scipy.io import savemat

    x = signal(1)
    mat = signal(2, k=3)
    ints = (signal(3) * 1000).astype(np.int16)
    path = tmp_path / "rec.mat"
    savemat(
        path,
        {"x": x, "X": mat, "counts": ints, "fs": FS, "note": "test rig", "short": [1.0, 2.0]},
        do_compression=compress,
        oned_as="column",
    )
    info, got = inspect(run_cli, tmp_path, path, "--variable", "x")
    assert info["format"] == "mat"
    assert info["sample_rate"] == FS
    assert info["samples"] == N
    assert np.array_equal(got, x)
    # the matrix's columns are X/0..X/2, time along the longer axis
    assert info["columns"] == ["x", "X/0", "X/1", "X/2", "counts"]
    for j in range(3):
        _, got = inspect(run_cli, tmp_path, path, "--variable", "X", "--column", j)
        assert np.array_equal(got, mat[:, j])
    _, got = inspect(run_cli, tmp_path, path, "--column", "counts")
    assert np.array_equal(got, ints.astype(np.float64))
    err = refused(run_cli, path, "--variable", "X", "--out", tmp_path / "o.npy")
    assert '"X" is not one column but 3 ("X/0" to "X/2")' in err
    err = refused(run_cli, path, "--variable", "vib", "--out", tmp_path / "o.npy")
    assert 'has no column "vib"; available columns are 0 "x", 1 "X/0"' in err


def test_mat5_row_vector_and_dt(run_cli, tmp_path):
    from scipy.io import savemat

    x = signal(4)
    path = tmp_path / "row.mat"
    savemat(path, {"acc": x[np.newaxis, :], "dt": 1.0 / 20000.0})
    info, got = inspect(run_cli, tmp_path, path)
    assert np.array_equal(got, x)
    assert info["sample_rate"] == 1.0 / (1.0 / 20000.0)


def test_mat5_without_a_numeric_variable_is_refused(run_cli, tmp_path):
    from scipy.io import savemat

    path = tmp_path / "text.mat"
    savemat(path, {"note": "no numbers here"})
    err = refused(run_cli, path)
    assert "holds no numeric vector, matrix or channel" in err


def test_mat5_truncated_and_corrupt(run_cli, tmp_path):
    from scipy.io import savemat

    path = tmp_path / "rec.mat"
    savemat(path, {"x": signal(5)}, do_compression=True)
    trunc, corrupt = damaged(path, tmp_path, 128)
    assert "is not a readable MAT file" in refused(run_cli, trunc)
    assert "is not a readable MAT file" in refused(run_cli, corrupt)


# --- MATLAB v7.3 (HDF5, written with h5py as MATLAB lays it out) -------------


def write_mat73(path, variables, compress):
    """A v7.3 MAT file as MATLAB writes it: a 512-byte user block holding
    the MAT header, each variable a root dataset of the transposed shape
    with its MATLAB_class attribute."""
    import h5py

    with h5py.File(path, "w", userblock_size=512) as f:
        for name, value in variables.items():
            a = np.atleast_2d(np.asarray(value))
            if a.shape[0] == 1 and np.ndim(value) == 1:
                a = a.T  # a MATLAB column vector, n x 1
            kw = {"compression": "gzip", "shuffle": True} if compress and a.size > 1 else {}
            ds = f.create_dataset(name, data=a.T, **kw)
            cls = {"float64": "double", "float32": "single", "int16": "int16"}[a.dtype.name]
            ds.attrs["MATLAB_class"] = np.bytes_(cls)
    header = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 ."
    header = header.ljust(116, b" ") + b"\0" * 8 + b"\x00\x02" + b"IM"
    with open(path, "r+b") as f:
        f.write(header)


@pytest.mark.parametrize("compress", [False, True])
def test_mat73_variables_round_trip(run_cli, tmp_path, compress):
    x = signal(6)
    mat = signal(7, k=2)
    ints = (signal(8) * 1000).astype(np.int16)
    path = tmp_path / "rec73.mat"
    write_mat73(path, {"x": x, "M": mat, "counts": ints, "fs": np.float64(FS)}, compress)
    info, got = inspect(run_cli, tmp_path, path, "--variable", "x")
    assert info["format"] == "hdf5"
    assert info["sample_rate"] == FS
    assert np.array_equal(got, x)
    assert sorted(info["columns"]) == sorted(["x", "M/0", "M/1", "counts"])
    for j in range(2):
        _, got = inspect(run_cli, tmp_path, path, "--variable", "M", "--column", j)
        assert np.array_equal(got, mat[:, j])
    _, got = inspect(run_cli, tmp_path, path, "--variable", "counts")
    assert np.array_equal(got, ints.astype(np.float64))


def test_mat73_truncated_and_corrupt(run_cli, tmp_path):
    path = tmp_path / "rec73.mat"
    write_mat73(path, {"x": signal(9)}, compress=False)
    trunc, corrupt = damaged(path, tmp_path, 512 + 8)
    assert "is not a readable MAT v7.3/HDF5 file" in refused(run_cli, trunc)
    assert "is not a readable MAT v7.3/HDF5 file" in refused(run_cli, corrupt)


# --- National Instruments TDMS (nptdms) -------------------------------------


def write_tdms(path, inc=1.0 / 51200.0, segments=2):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    acc = signal(10)
    tach = (signal(11) > 0).astype(np.int32) * 5
    other = signal(12)
    half = N // 2
    with TdmsWriter(path) as w:
        for s in range(segments):
            sl = slice(0, half) if s == 0 else slice(half, N)
            if segments == 1:
                sl = slice(0, N)
            w.write_segment(
                [
                    GroupObject("Vibration"),
                    ChannelObject("Vibration", "acc", acc[sl], properties={"wf_increment": inc, "unit_string": "g"}),
                    ChannelObject("Vibration", "tach", tach[sl], properties={"wf_increment": inc}),
                    ChannelObject("Other", "acc", other[sl], properties={"wf_increment": inc}),
                ]
            )
    return acc, tach, other


@pytest.mark.parametrize("segments", [1, 2])
def test_tdms_channels_round_trip(run_cli, tmp_path, segments):
    inc = 1.0 / 51200.0
    path = tmp_path / "rec.tdms"
    acc, tach, other = write_tdms(path, inc, segments)
    info, got = inspect(run_cli, tmp_path, path, "--column", "Vibration/acc")
    assert info["format"] == "tdms"
    assert info["columns"] == ["Vibration/acc", "Vibration/tach", "Other/acc"]
    assert info["sample_rate"] == 1.0 / inc
    assert np.array_equal(got, acc)
    _, got = inspect(run_cli, tmp_path, path, "--variable", "Vibration", "--column", "tach")
    assert np.array_equal(got, tach.astype(np.float64))
    _, got = inspect(run_cli, tmp_path, path, "--column", "Other/acc")
    assert np.array_equal(got, other)
    err = refused(run_cli, path, "--column", "Vibration", "--out", tmp_path / "o.npy")
    assert '"Vibration" is not one column but 2' in err


def test_tdms_truncated_and_corrupt(run_cli, tmp_path):
    path = tmp_path / "rec.tdms"
    write_tdms(path, segments=1)
    trunc, corrupt = damaged(path, tmp_path, 4)
    assert "is not a readable TDMS file" in refused(run_cli, trunc)
    assert "is not a readable TDMS file" in refused(run_cli, corrupt)


# --- Parquet (pyarrow) -------------------------------------------------------


@pytest.mark.parametrize("compression", ["none", "snappy"])
def test_parquet_columns_round_trip(run_cli, tmp_path, compression):
    import pyarrow as pa
    import pyarrow.parquet as pq

    a1 = signal(13)
    a2 = signal(14).astype(np.float32)
    tach = (signal(15) * 100).astype(np.int64)
    label = np.array(["x"] * N)
    path = tmp_path / "rec.parquet"
    table = pa.table({"a1": a1, "a2": a2, "tach": tach, "label": label})
    pq.write_table(table, path, compression=compression, row_group_size=1000)
    info, got = inspect(run_cli, tmp_path, path, "--column", "a1")
    assert info["format"] == "parquet"
    assert info["columns"] == ["a1", "a2", "tach"]
    assert info["samples"] == N and info["sample_rate"] is None
    assert np.array_equal(got, a1)
    _, got = inspect(run_cli, tmp_path, path, "--column", "a2")
    assert np.array_equal(got, a2.astype(np.float64))
    _, got = inspect(run_cli, tmp_path, path, "--column", "tach")
    assert np.array_equal(got, tach.astype(np.float64))


def test_parquet_null_and_other_codec_are_refused(run_cli, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = tmp_path / "nulls.parquet"
    pq.write_table(pa.table({"a1": pa.array([1.0, None, 3.0])}), path)
    err = refused(run_cli, path, "--column", "a1", "--out", tmp_path / "o.npy")
    assert "sample 1 of column" in err
    path = tmp_path / "gzip.parquet"
    pq.write_table(pa.table({"a1": signal(16)}), path, compression="gzip")
    err = refused(run_cli, path)
    assert "is not a readable Parquet file" in err and "GZIP" in err.upper()


def test_parquet_truncated_and_corrupt(run_cli, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = tmp_path / "rec.parquet"
    pq.write_table(pa.table({"a1": signal(17)}), path)
    trunc, corrupt = damaged(path, tmp_path, -24)
    assert "Parquet" in refused(run_cli, trunc)
    assert "is not a readable Parquet file" in refused(run_cli, corrupt)


# --- multi-channel WAV (scipy.io.wavfile) ------------------------------------


@pytest.mark.parametrize("dtype", ["int16", "int32", "float32"])
def test_wav_channels_round_trip(run_cli, tmp_path, dtype):
    from scipy.io import wavfile

    x = signal(18, k=4) * 0.2
    if dtype == "float32":
        data, scale = x.astype(np.float32), 1.0
    else:
        bits = np.iinfo(dtype).bits
        data = (x * 2 ** (bits - 2)).astype(dtype)
        scale = 1.0 / 2 ** (bits - 1)
    path = tmp_path / "rec.wav"
    wavfile.write(path, 48000, data)
    for j in range(4):
        info, got = inspect(run_cli, tmp_path, path, "--column", j)
        assert info["format"] == "wav" and info["sample_rate"] == 48000.0
        assert np.array_equal(got, data[:, j].astype(np.float64) * scale)


def test_wav_truncated_and_corrupt(run_cli, tmp_path):
    from scipy.io import wavfile

    path = tmp_path / "rec.wav"
    wavfile.write(path, 48000, (signal(19, k=2) * 1000).astype(np.int16))
    _, corrupt = damaged(path, tmp_path, 12)
    assert "is not a readable WAV file" in refused(run_cli, corrupt)
    # a WAV cut inside its data chunk
    trunc = tmp_path / "trunc.wav"
    trunc.write_bytes(path.read_bytes()[:30])
    assert "WAV" in refused(run_cli, trunc)
