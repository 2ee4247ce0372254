"""Hostile and huge input through the Python module: sizes bounded before anything is allocated
(ValueError or MemoryError, never an abort), models that overflow refused at load, files
written atomically, special files refused without blocking."""
import json
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

import metahandles as mh


@pytest.fixture(scope="module")
def spot():
    from conftest import DATA

    return mh.load_mesh(DATA / "meshes" / "clean" / "spot.obj")


def test_huge_counts_are_value_errors(spot):
    with pytest.raises(ValueError, match="surface samples asked for"):
        mh.sample_surface(spot["vertices"], spot["faces"], 10**12)
    with pytest.raises(ValueError, match="handles is 100000000: it must be between 1 and 1024"):
        mh.init_model(handles=10**8)
    with pytest.raises(ValueError, match="control points is 1000000000"):
        mh.init_model(control_points=10**9)
    with pytest.raises(ValueError, match="points is 1000000000000: it must be between 1 and 4194304"):
        mh.init_model(points=10**12)
    with pytest.raises(ValueError, match="points is 1000000000: it must be between 1 and 4194304"):
        mh.compute_weights(spot["vertices"], spot["faces"], points=10**9)


def test_a_lattice_too_large_for_the_machine_is_a_memory_error(data):
    bunny = mh.load_mesh(data / "meshes" / "clean" / "bunny.off")
    with pytest.raises(MemoryError, match=r"^lattice resolution 256 needs about \d+ GB; this machine has .* free; use \d+ or less$"):
        mh.compute_weights(bunny["vertices"], bunny["faces"], resolution=256)


def doctor(src, dst, metadata=None, tensor=None, value=None):
    """A copy of a safetensors model with metadata changed, or one f32 tensor filled with value."""
    raw = src.read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    body = bytearray(raw[8 + n :])
    header["__metadata__"].update(metadata or {})
    if tensor is not None:
        start, end = header[tensor]["data_offsets"]
        body[start:end] = np.full((end - start) // 4, value, dtype="<f4").tobytes()
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 8)
    dst.write_bytes(struct.pack("<Q", len(text)) + text + bytes(body))


@pytest.fixture
def model_file(tmp_path):
    path = tmp_path / "m.safetensors"
    mh.init_model(seed=1, control_points=12, handles=4, points=256, category="test").save(path)
    return path


@pytest.mark.parametrize(
    "change, message",
    [
        ({"handles": "100000000"}, 'metadata "handles" is 100000000, outside 1 to 1024'),
        ({"control_points": "1000000000"}, 'metadata "control_points" is 1000000000, outside 1 to 10000'),
        ({"points": "1000000000000"}, 'metadata "points" is 1000000000000, outside 1 to 4194304'),
        ({"range_scale": "1e308"}, "its ranges on a test shape are not finite"),
    ],
)
def test_bad_model_metadata_is_a_model_error(model_file, tmp_path, change, message):
    bad = tmp_path / "bad.safetensors"
    doctor(model_file, bad, metadata=change)
    with pytest.raises(mh.ModelError) as e:
        mh.load_model(bad)
    assert message in str(e.value)


def test_overflowing_weights_are_a_model_error(model_file, tmp_path):
    bad = tmp_path / "bad.safetensors"
    doctor(model_file, bad, tensor="conv33.weight", value=3e38)
    with pytest.raises(mh.ModelError, match="on a test shape are not finite"):
        mh.load_model(bad)
    assert mh.load_model(model_file).metadata["handles"] == 4


SAVE_UNDER_A_SIZE_LIMIT = """
import resource, sys
import metahandles as mh
model = mh.init_model(seed=1, control_points=12, handles=4)
resource.setrlimit(resource.RLIMIT_FSIZE, (65536, 65536))
try:
    model.save(sys.argv[1])
except OSError as e:
    print(e)
    sys.exit(3)
"""


def test_a_failed_save_keeps_the_old_file_and_says_why(tmp_path):
    path = tmp_path / "model.safetensors"
    path.write_bytes(b"the old model")
    r = subprocess.run([sys.executable, "-c", SAVE_UNDER_A_SIZE_LIMIT, str(path)], capture_output=True, text=True)
    assert r.returncode == 3, r.stderr
    assert r.stdout.strip() == (
        f"cannot write {path}: the file would be larger than this process may write (its file size limit); "
        "the file was left as it was"
    )
    assert path.read_bytes() == b"the old model"
    assert os.listdir(tmp_path) == ["model.safetensors"]


def test_write_tet_mesh_replaces_the_file_whole(tmp_path):
    path = tmp_path / "t.mesh"
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    mh.write_tet_mesh(path, vertices, np.array([[0, 1, 2, 3]]))
    mh.write_tet_mesh(path, vertices * 2, np.array([[0, 1, 2, 3]]))
    assert mh.read_tet_mesh(path)[0].max() == 2.0
    assert os.listdir(tmp_path) == ["t.mesh"]


def test_special_files_are_value_errors(tmp_path):
    zero = tmp_path / "zero.obj"
    zero.symlink_to("/dev/zero")
    fifo = tmp_path / "pipe.obj"
    os.mkfifo(fifo)
    for path in (zero, fifo):
        with pytest.raises(ValueError, match="is not a regular file"):
            mh.load_mesh(path)
    with pytest.raises(ValueError, match="is not a regular file"):
        mh.load_model(fifo)


def test_outputs_onto_devices_and_links(tmp_path):
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    tets = np.array([[0, 1, 2, 3]])
    # A link to /dev/null and a FIFO were replaced by regular files (as root, /dev/null itself).
    null = tmp_path / "null.mesh"
    null.symlink_to("/dev/null")
    fifo = tmp_path / "pipe.mesh"
    os.mkfifo(fifo)
    for path in (null, fifo):
        with pytest.raises(ValueError, match=r"is not a regular file \(a device, pipe or socket\)"):
            mh.write_tet_mesh(path, vertices, tets)
    assert null.is_symlink() and os.path.realpath(null) == "/dev/null"
    assert fifo.is_fifo()
    # A link to a file writes the file; the link stays.
    link = tmp_path / "link.mesh"
    link.symlink_to("real.mesh")
    mh.write_tet_mesh(link, vertices, tets)
    assert link.is_symlink() and mh.read_tet_mesh(tmp_path / "real.mesh")[1].tolist() == [[0, 1, 2, 3]]


def test_repeated_tets_and_meshes_out_of_scale_are_mesh_errors():
    # A cube of 6 Kuhn tets, five corners as handles.
    corners = np.array([[(b >> k) & 1 for k in range(3)] for b in range(8)], float)
    tets = []
    for order in ([0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]):
        corner, tet = 0, [0]
        for axis in order:
            corner |= 1 << axis
            tet.append(corner)
        tets.append(tet)
    tets = np.array(tets)
    handles = np.array([0, 3, 5, 6, 7])
    w = mh.biharmonic_coordinates(corners, tets, handles)
    assert np.abs(w @ corners[handles] - corners).max() < 1e-12
    # The same tet twice gave weights without linear precision, with no error.
    with pytest.raises(mh.MeshError, match="element 6 repeats element 2"):
        mh.biharmonic_coordinates(corners, np.vstack([tets, tets[2][::-1]]), handles)
    # Every tet was "degenerate" at these scales.
    for scale in (1e100, 1e-100):
        with pytest.raises(mh.MeshError, match=r"the vertices span 1\.0e-?100, outside 1e-40 to 1e40: scale the mesh"):
            mh.biharmonic_coordinates(corners * scale, tets, handles)


def test_index_arrays_that_the_int64_cast_would_change_are_value_errors():
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    # 2^64-1 was reported as -1; a fraction was truncated silently.
    with pytest.raises(ValueError, match="faces holds index 18446744073709551615, larger than any array can have"):
        mh.prepare_mesh(vertices, np.array([[0, 1, 2**64 - 1]], dtype=np.uint64))
    with pytest.raises(ValueError, match="faces holds 0.5, not a whole number"):
        mh.prepare_mesh(vertices, np.array([[0.5, 1, 2]]))
    with pytest.raises(ValueError, match="handles holds 1.5, not a whole number"):
        mh.biharmonic_coordinates(vertices, np.array([[0, 1, 2, 3]]), np.array([0, 1.5, 2, 3]))
    # Whole numbers in any dtype are indices.
    for faces in (np.array([[0.0, 1.0, 2.0]]), np.array([[0, 1, 2]], dtype=np.uint64), [[0, 1, 2]]):
        assert mh.prepare_mesh(vertices, faces)["faces"].tolist() == [[0, 1, 2]]


def test_a_fan_of_coincident_vertices_loads(tmp_path):
    # A 50000-triangle STL fan repeats its centre once per triangle: the weld paired every copy
    # with every earlier one and the interpreter was killed.
    n = 50_000
    angles = np.arange(n + 1) * 2 * np.pi / n
    rim = np.stack([np.cos(angles), np.sin(angles), np.zeros(n + 1)], 1).astype(np.float32)
    record = np.zeros(n, dtype=[("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])
    record["normal"][:, 2] = 1
    record["corners"][:, 1] = rim[:-1]
    record["corners"][:, 2] = np.roll(rim[:-1], -1, axis=0)
    path = tmp_path / "fan.stl"
    path.write_bytes(bytes(80) + struct.pack("<I", n) + record.tobytes())
    fan = mh.load_mesh(path)
    assert fan["report"]["file_vertices"] == 3 * n
    assert len(fan["vertices"]) == n + 1 and len(fan["faces"]) == n
