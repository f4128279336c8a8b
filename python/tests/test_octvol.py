"""Tests of the Python module octvol: run by ctest (python/CMakeLists.txt) with
PYTHONPATH at build/python and OCTVOL_BIN_DIR at build/bin; or by hand:
PYTHONPATH=build/python OCTVOL_BIN_DIR=build/bin /usr/bin/python3 -m pytest python/tests
"""
import json
import os
import subprocess

import numpy as np
import pytest

import octvol

CH2 = "/usr/share/mricron/templates/ch2.nii.gz"
BIN = os.environ.get("OCTVOL_BIN_DIR", os.path.join(os.path.dirname(__file__), "../../build/bin"))


def tool(name, *args):
    return subprocess.run([os.path.join(BIN, name), *map(str, args)], check=True,
                          capture_output=True, text=True).stdout


@pytest.fixture(scope="module")
def ch2(tmp_path_factory):
    if not os.path.exists(CH2):
        pytest.skip(CH2 + " is not installed (Debian package mricron-data)")
    path = tmp_path_factory.mktemp("ch2") / "ch2.octv"
    tool("octbuild", CH2, "-o", path, "--range", "brain=40:255", "-q")
    return path


def read_exr(path):
    import OpenImageIO as oiio
    image = oiio.ImageInput.open(str(path))
    assert image is not None, oiio.geterror()
    spec = image.spec()
    assert spec.nchannels == 4 and spec.format == oiio.FLOAT
    pixels = image.read_image(oiio.FLOAT)
    image.close()
    return pixels


def test_open_and_info_match_the_tool(ch2):
    v = octvol.open(ch2)
    assert v.path == str(ch2)
    assert v.info == json.loads(tool("octbuild", "info", "--json", ch2))
    assert v.info["dims"] == [181, 217, 181]
    assert v.info["voxel_type"] == "uint8"
    assert [s["name"] for s in v.info["selections"]] == ["brain"]


def test_voxels_equal_nibabel(ch2):
    import nibabel
    nifti = np.asarray(nibabel.load(CH2).dataobj.get_unscaled())  # (x, y, z)
    voxels = octvol.open(ch2).voxels()
    assert voxels.dtype == nifti.dtype and voxels.flags.c_contiguous
    assert voxels.shape == nifti.shape[::-1]
    assert np.array_equal(voxels, nifti.transpose(2, 1, 0))


def test_subvolume_and_level(ch2):
    v = octvol.open(ch2)
    whole = v.voxels()
    part = v.voxels(subvolume=((10, 20, 30), (50, 41, 33)))
    assert np.array_equal(part, whole[30:33, 20:41, 10:50])
    assert np.array_equal(v.voxels(subvolume="10,20,30:50,41,33"), part)
    level1 = v.voxels(level=1)
    assert list(level1.shape[::-1]) == v.info["levels"][1]["dims"]
    with pytest.raises(octvol.UsageError, match="subvolume"):
        v.voxels(subvolume=((0, 0, 0), (182, 10, 10)))  # past x
    with pytest.raises(ValueError, match="subvolume"):
        v.voxels(subvolume=((5, 0, 0), (5, 10, 10)))  # empty
    with pytest.raises(octvol.UsageError, match="level 9"):
        v.voxels(level=9)


# Each set of keywords and the octrender flags that say the same.
RENDERS = [
    ({"size": (48, 40)}, ["--size", "48x40"]),
    ({"size": "40x32", "preset": "bone", "azimuth": 75.5, "elevation": -10, "step": 0.5,
      "subvolume": ((0, 0, 40), (181, 217, 120)), "selection": "brain"},
     ["--size", "40x32", "--preset", "bone", "--azimuth", "75.5", "--elevation", "-10",
      "--step", "0.5", "--subvolume", "0,0,40:181,217,120", "--selection", "brain"]),
    ({"size": (32, 32), "method": "rc-brute", "supersample": 2, "ray_spacing": "auto",
      "depth_cue": 0.3, "mip": True, "lod": 1, "threads": 2},
     ["--size", "32x32", "--method", "rc-brute", "--supersample", "2", "--ray-spacing", "auto",
      "--depth-cue", "0.3", "--mip", "--lod", "1", "-j", "2"]),
    ({"size": (32, 24), "method": "tm", "texture_format": "value", "zoom": 1.5, "pan": (2, -3)},
     ["--size", "32x24", "--method", "tm", "--texture-format", "value", "--zoom", "1.5",
      "--pan", "2,-3"]),
    ({"size": (40, 32), "perspective": 50, "clip": (1, 0, 0, -5), "window": (80, 120),
      "preset": "translucent"},
     ["--size", "40x32", "--perspective", "50", "--clip", "1,0,0,-5", "--window", "80,120",
      "--preset", "translucent"]),
    ({"size": (32, 32), "perspective": 90, "distance": 0.4, "preset": "translucent"},
     ["--size", "32x32", "--perspective", "90", "--distance", "0.4", "--preset", "translucent"]),
    ({"size": (32, 32), "method": "tm", "perspective": 30,
      "clip": [(0, 1, 0, 0), (0, 0, -1, 20)], "index_space": True},
     ["--size", "32x32", "--method", "tm", "--perspective", "30", "--clip", "0,1,0,0",
      "--clip", "0,0,-1,20", "--index-space"]),
]


@pytest.mark.parametrize("kwargs,flags", RENDERS)
def test_render_equals_octrender_bit_for_bit(ch2, tmp_path, kwargs, flags):
    exr = tmp_path / "frame.exr"
    tool("octrender", "render", ch2, "-o", exr, "-q", *flags)
    expected = read_exr(exr)
    image = octvol.open(ch2).render(**kwargs)
    assert image.dtype == np.float32 and image.shape == expected.shape
    assert image.shape[2] == 4 and image[..., :3].max() > 0  # something is drawn
    assert np.array_equal(image.view(np.uint32), expected.view(np.uint32))


# background= means what --background does, with the same default (opaque black): the
# arrays are the EXR's floats for each; transparent keeps the renderer's own alpha,
# and an opaque background fills what it lacks: c + (1 - a) * background, alpha 1.
@pytest.mark.parametrize("background,flag", [
    (None, None), ("transparent", "transparent"), ("white", "white"),
    ((0.2, 0.4, 0.6), "0.2,0.4,0.6"), ("#336699", "#336699")])
def test_background_equals_octrender_bit_for_bit(ch2, tmp_path, background, flag):
    exr = tmp_path / "frame.exr"
    tool("octrender", "render", ch2, "-o", exr, "-q", "--size", "32x24",
         *(["--background", flag] if flag else []))
    kwargs = {"size": (32, 24)} | ({"background": background} if background else {})
    image = octvol.open(ch2).render(**kwargs)
    assert np.array_equal(image.view(np.uint32), read_exr(exr).view(np.uint32))
    clear = octvol.open(ch2).render(size=(32, 24), background="transparent")
    if background == "transparent":
        assert clear[..., 3].min() == 0  # the corners are uncovered
        return
    colour = {None: (0, 0, 0), "white": (1, 1, 1), "#336699": (0x33 / 255, 0x66 / 255, 0x99 / 255)}
    rgb = np.array(colour.get(background, background), np.float32)
    assert np.all(image[..., 3] == 1)
    assert np.allclose(image[..., :3], clear[..., :3] + (1 - clear[..., 3:]) * rgb, atol=1e-6)


def test_turntable_equals_octrender_frames(ch2, tmp_path):
    tool("octrender", "render", ch2, "-o", tmp_path / "t.exr", "-q", "--size", "24x24",
         "--frames", "3", "--orbit", "90")
    frames = octvol.open(ch2).turntable(3, orbit=90, size=(24, 24))
    assert len(frames) == 3
    for f, image in enumerate(frames):
        expected = read_exr(tmp_path / f"t_{f:04d}.exr")
        assert np.array_equal(image.view(np.uint32), expected.view(np.uint32))
    assert not np.array_equal(frames[0], frames[1])


def test_render_keyword_errors(ch2):
    v = octvol.open(ch2)
    with pytest.raises(TypeError, match="'azimuht'.*did you mean 'azimuth'"):
        v.render(azimuht=30)
    with pytest.raises(TypeError, match="'output'"):
        v.render(output="x.png")
    with pytest.raises(TypeError, match="turntable"):
        v.render(frames=3)
    with pytest.raises(TypeError, match="azimuth must be a number"):
        v.render(azimuth="30")
    with pytest.raises(octvol.UsageError, match="--method 'raytrace': expected rc"):
        v.render(method="raytrace")
    with pytest.raises(ValueError, match="--size '0,8': each side must lie in 1..16384"):
        v.render(size=(0, 8))
    with pytest.raises(octvol.UsageError, match="--tf or --preset, not both"):
        v.render(tf="x.tf", preset="bone")
    with pytest.raises(octvol.UsageError, match="selection"):
        v.render(size=(8, 8), selection="nosuch")
    with pytest.raises(octvol.UsageError, match="--background 'pink': expected black, white"):
        v.render(size=(8, 8), background="pink")
    with pytest.raises(octvol.UsageError, match="--background '2,0,0': each of r,g,b"):
        v.render(size=(8, 8), background=(2, 0, 0))


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.int16, np.float32])
def test_build_from_numpy_round_trips(tmp_path, dtype):
    rng = np.random.default_rng(7)
    a = (rng.random((19, 23, 37)) * 200 - (50 if dtype in (np.int16, np.float32) else 0))
    a = a.astype(dtype)
    a[:5] = 0  # some empty bricks
    v = octvol.build(a, tmp_path / "a.octv", ranges=[(10, 150)], spacing=(0.5, 0.75, 2),
                     brick=16, levels=2)
    assert v.info["dims"] == [37, 23, 19]
    assert v.info["spacing"] == [0.5, 0.75, 2]
    assert v.info["voxel_type"] == np.dtype(dtype).name
    assert len(v.info["levels"]) == 2
    back = v.voxels()
    assert back.dtype == a.dtype and np.array_equal(back, a)
    assert "octvol.build(<NumPy array>" in v.info["provenance"]["command_line"]


def test_build_takes_views_and_other_byte_orders(tmp_path):
    a = np.arange(8 * 9 * 10, dtype=np.uint16).reshape(10, 9, 8)
    view = a.transpose(0, 2, 1)  # not C-contiguous
    assert np.array_equal(octvol.build(view, tmp_path / "v.octv").voxels(), view)
    big = a.astype(">u2")
    assert np.array_equal(octvol.build(big, tmp_path / "b.octv").voxels(), a)


def test_build_from_a_path_equals_octbuild(ch2, tmp_path):
    v = octvol.build(CH2, tmp_path / "p.octv", ranges={"brain": (40, 255)}, levels="auto")
    assert v.info["selections"] == octvol.open(ch2).info["selections"]
    assert np.array_equal(v.voxels(), octvol.open(ch2).voxels())


def test_build_errors(tmp_path):
    a = np.zeros((4, 4, 4), np.uint8)
    with pytest.raises(TypeError, match=r"not int32: convert with a.astype\(np.uint16\)"):
        octvol.build(a.astype(np.int32), tmp_path / "x.octv")
    with pytest.raises(TypeError, match=r"a.astype\(np.float32\)"):
        octvol.build(a.astype(np.float64), tmp_path / "x.octv")
    with pytest.raises(octvol.UsageError, match="3 axes"):
        octvol.build(a[0], tmp_path / "x.octv")
    with pytest.raises(octvol.UsageError, match="--brick 7 is not a power of two"):
        octvol.build(a, tmp_path / "x.octv", brick=7)
    with pytest.raises(octvol.UsageError, match="raw file"):
        octvol.build(a, tmp_path / "x.octv", dims=(4, 4, 4))
    with pytest.raises(TypeError, match="'rnages'.*did you mean 'ranges'"):
        octvol.build(a, tmp_path / "x.octv", rnages="1:2")
    with pytest.raises(octvol.InputError, match="spacing"):
        octvol.build(a, tmp_path / "x.octv", spacing=(1, 1, 1e12))
    with pytest.raises(octvol.InputError, match="NaN"):
        octvol.build(np.full((4, 4, 4), np.nan, np.float32), tmp_path / "x.octv")
    octvol.build(a, tmp_path / "x.octv")
    with pytest.raises(octvol.IoError) as exists:
        octvol.build(a, tmp_path / "x.octv")
    assert isinstance(exists.value, OSError)
    octvol.build(a + 1, tmp_path / "x.octv", force=True)
    assert octvol.open(tmp_path / "x.octv").voxels().max() == 1


def test_build_labels(tmp_path):
    a = np.zeros((12, 10, 8), np.uint8)
    a[2:6, 2:6, 2:6] = 3
    a[7:, :, 4:] = 9
    v = octvol.build(a, tmp_path / "l.octv", labels=True, levels=2)
    assert v.info["content"] == "labels"
    assert v.info["levels"][1]["reduction"] == "mode"
    assert [s["name"] for s in v.info["selections"]] == ["labels"]
    for p in (1, 50, 99):  # uint8: exact
        assert v.info["percentiles"][str(p)] == np.percentile(a, p, method="inverted_cdf")
    assert octvol.build(a, tmp_path / "i.octv").info["content"] == "intensity"
    with pytest.raises(octvol.UsageError, match="--reduce mean with --labels"):
        octvol.build(a, tmp_path / "m.octv", labels=True, reduce="mean")
    with pytest.raises(octvol.UsageError, match="--labels: .* float32 voxels"):
        octvol.build(a.astype(np.float32), tmp_path / "f.octv", labels=True)
    # An .octv label map rebuilt stays one, unless intensity=True.
    assert octvol.build(tmp_path / "l.octv", tmp_path / "r.octv").info["content"] == "labels"
    again = octvol.build(tmp_path / "l.octv", tmp_path / "n.octv", intensity=True)
    assert again.info["content"] == "intensity"
    with pytest.raises(octvol.UsageError, match="contradict"):
        octvol.build(a, tmp_path / "c.octv", labels=True, intensity=True)


def test_ranges_are_in_real_units(tmp_path):
    # A NIfTI with scl_inter -1024 (as CT stores HU): ranges are given in HU, kept in
    # stored units, and reported in both.
    import nibabel as nib
    a = np.zeros((16, 16, 16), np.int16)
    a[4:12, 4:12, 4:12] = 2024  # 1000 HU
    img = nib.Nifti1Image(a, np.eye(4))
    img.header.set_slope_inter(1, -1024)
    nib.save(img, tmp_path / "ct.nii")
    v = octvol.build(tmp_path / "ct.nii", tmp_path / "ct.octv", ranges="bone=300:3000")
    bone = [s for s in v.info["selections"] if s["name"] == "bone"][0]
    assert (bone["lo"], bone["hi"]) == (1324, 4024)
    assert (bone["real_lo"], bone["real_hi"]) == (300, 3000)
    assert bone["blocks"] > 0


def test_open_errors(tmp_path):
    with pytest.raises(octvol.IoError) as missing:
        octvol.open(tmp_path / "missing.octv")
    assert isinstance(missing.value, OSError) and "missing.octv" in str(missing.value)
    (tmp_path / "text.octv").write_text("not an octree volume\n" * 100)
    with pytest.raises(octvol.FormatError) as other:
        octvol.open(tmp_path / "text.octv")
    assert isinstance(other.value, octvol.Error) and "text.octv" in str(other.value)
    with pytest.raises(TypeError):
        octvol.open(42)
    assert issubclass(octvol.UsageError, ValueError) and issubclass(octvol.InputError, ValueError)


def test_build_stores_the_affine(tmp_path):
    a = np.arange(6 * 5 * 4, dtype=np.uint8).reshape(4, 5, 6)
    affine = np.array([[-0.5, 0, 0, 10], [0, 0, 2, -20], [0, 0.75, 0, 30], [0, 0, 0, 1]])
    v = octvol.build(a, tmp_path / "w.octv", affine=affine, spacing=(0.5, 0.75, 2))
    world = v.info["world"]
    assert world["oriented"] is True
    assert world["orientation"] == "LSA"
    assert np.array_equal(np.array(world["affine"]), affine)
    assert octvol.build(a, tmp_path / "n.octv").info["world"]["oriented"] is False


def test_h5py_reads_the_voxels_and_the_attributes(ch2, tmp_path):
    """What an h5py user sees, with the plugin the build makes (installed, it sits where
    HDF5 looks by default and no variable is needed)."""
    pytest.importorskip("h5py")
    script = (
        "import h5py, json, sys\n"
        "f = h5py.File(sys.argv[1], 'r')\n"
        "v = f['voxels']\n"
        "print(json.dumps({'shape': list(v.shape), 'axis_order': v.attrs['axis_order'].decode(),"
        " 'affine': f.attrs['affine'].tolist(), 'sum': int(v[...].astype('int64').sum()),"
        " 'provenance': json.loads(f.attrs['provenance'])['tool']}))\n")
    env = dict(os.environ, HDF5_PLUGIN_PATH=os.path.join(BIN, "..", "hdf5-plugins"))
    out = subprocess.run(["/usr/bin/python3", "-c", script, str(ch2)], env=env, check=True,
                         capture_output=True, text=True).stdout
    got = json.loads(out)
    vol = octvol.open(ch2)
    assert got["shape"] == vol.info["dims"][::-1]
    assert got["axis_order"] == "zyx"
    assert got["affine"] == vol.info["world"]["affine"]
    assert got["sum"] == int(vol.voxels().astype(np.int64).sum())
    assert got["provenance"] == "octbuild"
