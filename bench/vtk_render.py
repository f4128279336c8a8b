#!/usr/bin/python3
"""vtk_render: VTK 9's volume mappers as a peer of octrender (bench/vtk_bench.py,
bench/evaluate.py), as bench/volpack/vp_render.c is VolPack's.

Loads a raw volume (x fastest; or a NIfTI file through vtkNIFTIImageReader, voxels
in file order), renders it offscreen with one of VTK's mappers, times RUNS frames
after WARMUP untimed ones (frame 0, with the texture upload, shader compilation or
gradient encoding, is a warm-up), writes the last image as PNG (RGB over black) and
prints one JSON object. Run it with Debian's /usr/bin/python3 (python3-vtk9).

Mappers (--mapper):
  gpu    vtkOpenGLGPUVolumeRayCastMapper (what vtkGPUVolumeRayCastMapper makes);
         on this machine's Mesa it runs in llvmpipe, the rasterizer octrender's tm uses
  cpu    vtkFixedPointVolumeRayCastMapper, on VTK's default thread count
         (vtkMultiThreader: every core)
  smart  vtkSmartVolumeMapper, which picks one of the two (reported as smart_mode)
A frame is Render() and the read-back of the window's pixels (octrender's frame
ends with glReadPixels too): frame_ms; render_ms and readback_ms split it.

Offscreen: Debian's VTK 9.1 is built with X only (vtkXOpenGLRenderWindow; no
vtkOSOpenGLRenderWindow or vtkEGLRenderWindow in the package), and
SetOffScreenRendering(1) still needs an X display for its GLX context. Without
DISPLAY the script starts its own Xvfb (package xvfb) on a free display
(-displayfd), renders into VTK's offscreen framebuffer there and stops it on
exit. Mesa's GLX then renders in the client with llvmpipe (GL_RENDERER is in the
JSON), LP_NUM_THREADS as the environment has it (unset: one thread per core).

The view follows octrender's (lib/view/camera.cpp): world = voxel index x spacing,
the volume's centre at (dims - 1) / 2 x spacing, the eye along (sin az cos el,
cos az cos el, sin el) from the centre, z up, parallel projection, and the
bounding sphere of the voxel boxes (diameter |dims x spacing|) fitting the smaller
image side (ParallelScale = half the image height in world units); pixel centres
at half-pixel offsets, as both rasterize them.

The transfer function is octrender's preset (lib/shade/transfer_function.cpp:
surface, translucent, ramp, bone) over [--lo, --hi], which default to the data's
range as octrender's do; quadratic segments are sampled into 64 linear pieces
each, so that VTK's piecewise-linear functions follow octrender's ease. Scalars
are interpolated trilinearly and classified per sample (octrender's rc and
reference; tm classifies voxels into textures first). Samples are --step voxels
apart (world: step x the smallest spacing, no automatic adjustment), and the
opacity unit distance is the smallest spacing: VTK corrects a sample's opacity to
1 - (1 - a)^(sample distance / unit distance), octrender to 1 - (1 - a)^step.

Lighting, octrender's paper lighting (lib/shade/lighting.cpp) as far as VTK allows:
ambient 0.15, diffuse 0.7, specular 0.25, shininess 24, two-sided, four
directional lights fixed to the viewer (vtkLight camera lights: a key light from
the viewer, 0.6, and three fills, 0.25, tilted 40 degrees to upper left, upper
right and below); each light's ambient colour is 1/1.35 so that the ambient term
sums to 0.15 over the lights. What differs:
  - gpu (VTK 9.1's shader for several directional lights): the ambient term is
    0.15 white, not 0.15 x the sample's colour (closer to the truth than no
    ambient on ch2 surface and translucent, farther on ramp, whose grey is dark);
    the specular term is the last light's only (the shader assigns where it
    should add), so the key light is listed last and the fills give no
    highlights; gradients are central differences of the interpolated texture
    (octrender: Zucker-Hummel), and a zero gradient gets the ambient term only
    (octrender: ambient + diffuse); rays stop at opacity 1 - 1/255 (octrender:
    1 - 1/512 since issue 16, 0.99 before).
  - cpu: gradients are central differences encoded into quantised directions
    (vtkRecursiveSphereDirectionEncoder) and magnitudes; two-sided lighting flips
    a normal facing away from the viewer and then counts N.L > 0 only (octrender:
    |N.L| per light); values, opacities and colours are in 15-bit fixed point.
  - --no-shading: classification only, on both sides.
Background black; compare with `octrender compare IMAGE TRUTH --json --rgb`.

Usage: vtk_render.py --input FILE [--dims X,Y,Z --type uint8 --header BYTES
                     --spacing X,Y,Z] [--preset P] [--lo V --hi V] [--size WxH]
                     [--azimuth DEG] [--elevation DEG] [--step S]
                     [--mapper gpu|cpu|smart] [--runs N] [--warmup N]
                     [--no-shading] [-o OUT.png]
Exit codes: 0 success, 1 bad command line, 2 unusable input, 5 VTK or display error.
"""
import argparse
import array
import atexit
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time

TYPES = {"uint8": (1, "SetDataScalarTypeToUnsignedChar"), "int8": (1, "SetDataScalarTypeToSignedChar"),
         "uint16": (2, "SetDataScalarTypeToUnsignedShort"), "int16": (2, "SetDataScalarTypeToShort"),
         "float32": (4, "SetDataScalarTypeToFloat")}
AMBIENT, DIFFUSE, SPECULAR, SHININESS = 0.15, 0.7, 0.25, 24.0
TILT = math.radians(40.0)
SIDE, BACK = math.sin(TILT), -math.cos(TILT)
DIAGONAL = SIDE / math.sqrt(2.0)
# octrender's lights: direction towards the light in view space (x right, y up,
# z forward), intensity. The key light last (see the docstring: gpu's specular).
LIGHTS = [((-DIAGONAL, DIAGONAL, BACK), 0.25), ((DIAGONAL, DIAGONAL, BACK), 0.25),
          ((0.0, -SIDE, BACK), 0.25), ((0.0, 0.0, -1.0), 0.6)]
SEGMENT_PIECES = 64


def die(code, msg):
    print(f"vtk_render: {msg}", file=sys.stderr)
    sys.exit(code)


def preset_points(name, lo, hi):
    """octrender's preset: control points (value, r, g, b, a) and quadratic or not."""
    def p(f, r, g, b, a):
        return (lo + f * (hi - lo), r, g, b, a)
    if name == "surface":
        c = (0.96, 0.90, 0.80)
        return [p(0.30, *c, 0.0), p(0.40, *c, 1.0), p(1.00, *c, 1.0)], True
    if name == "bone":
        c = (0.95, 0.92, 0.84)
        return [p(0.55, *c, 0.0), p(0.70, *c, 0.9), p(1.00, *c, 0.9)], True
    if name == "translucent":
        return [p(0.15, 0.60, 0.20, 0.10, 0.00), p(0.50, 0.95, 0.55, 0.20, 0.08),
                p(1.00, 1.00, 0.95, 0.80, 0.30)], True
    if name == "ramp":
        return [p(0.0, 0, 0, 0, 0), p(1.0, 1, 1, 1, 1)], False
    die(1, f"--preset {name!r}: expected surface, bone, translucent or ramp")


def ease(t):
    return 2 * t * t if t < 0.5 else 1 - 2 * (1 - t) * (1 - t)


def tf_nodes(points, quadratic):
    """Linear nodes that follow octrender's interpolation (exact at the nodes)."""
    nodes = [points[0]]
    for a, b in zip(points, points[1:]):
        n = SEGMENT_PIECES if quadratic else 1
        for k in range(1, n + 1):
            t = k / n
            e = ease(t) if quadratic else t
            nodes.append((a[0] + t * (b[0] - a[0]),) + tuple(a[c] + e * (b[c] - a[c]) for c in range(1, 5)))
    return nodes


def start_xvfb():
    """A private Xvfb for VTK's GLX context; returns its display name."""
    try:
        r, w = os.pipe()
        proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x1024x24",
                                 "-nolisten", "tcp", "-noreset"], pass_fds=(w,),
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except FileNotFoundError:
        die(5, "no DISPLAY and no Xvfb: Debian's VTK needs an X display even offscreen "
               "(apt-get install xvfb, or set DISPLAY)")
    os.close(w)
    text = b""
    while not text.endswith(b"\n"):
        c = os.read(r, 1)
        if not c:
            break
        text += c
    os.close(r)
    if not text.strip():
        proc.kill()
        die(5, "Xvfb did not start")

    def stop():
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
    atexit.register(stop)
    return ":" + text.decode().strip()


def parse_triple(flag, text, kind):
    parts = text.replace("x", ",").split(",")
    try:
        v = [kind(p) for p in parts]
    except ValueError:
        v = []
    if len(v) != 3:
        die(1, f"{flag} {text!r}: expected X,Y,Z")
    return v


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--input", required=True)
    ap.add_argument("--dims", help="X,Y,Z (raw input)")
    ap.add_argument("--type", default="uint8", choices=sorted(TYPES))
    ap.add_argument("--header", type=int, default=0)
    ap.add_argument("--endian", default="little", choices=("little", "big"))
    ap.add_argument("--spacing", default=None, help="X,Y,Z (raw: default 1,1,1)")
    ap.add_argument("--preset", default="surface")
    ap.add_argument("--lo", type=float, default=None, help="preset range (default: the data's minimum)")
    ap.add_argument("--hi", type=float, default=None, help="(default: the data's maximum)")
    ap.add_argument("--size", default="512x512")
    ap.add_argument("--azimuth", type=float, default=30.0)
    ap.add_argument("--elevation", type=float, default=20.0)
    ap.add_argument("--orbit", type=float, default=0.0,
                    help="degrees of azimuth over all frames, warm-up included (default 0: one view)")
    ap.add_argument("--step", type=float, default=1.0, help="sample spacing along rays, in voxels")
    ap.add_argument("--mapper", default="gpu", choices=("gpu", "cpu", "smart"))
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--no-shading", action="store_true")
    ap.add_argument("-o", "--output", default="vtk_render.png")
    a = ap.parse_args()
    try:
        width, height = (int(s) for s in a.size.split("x"))
    except ValueError:
        die(1, f"--size {a.size!r}: expected WxH")
    if not (1 <= width <= 8192 and 1 <= height <= 8192):
        die(1, "--size: each side must lie in 1..8192")
    if a.runs < 1 or a.warmup < 0:
        die(1, "--runs must be at least 1 and --warmup 0 or more")
    if not (a.step > 0 and math.isfinite(a.step)):
        die(1, "--step must be positive")
    if not a.output.lower().endswith(".png"):
        die(1, "-o: expected a .png file")

    display = os.environ.get("DISPLAY") or start_xvfb()
    os.environ["DISPLAY"] = display
    from vtkmodules.vtkCommonCore import vtkMultiThreader, vtkVersion, vtkUnsignedCharArray
    from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction
    from vtkmodules.vtkIOImage import vtkImageImport, vtkNIFTIImageReader, vtkPNGWriter
    from vtkmodules.vtkRenderingCore import (vtkColorTransferFunction, vtkLight, vtkRenderWindow,
                                             vtkRenderer, vtkVolume, vtkVolumeProperty)
    import vtkmodules.vtkRenderingOpenGL2  # noqa: F401  (the OpenGL window and renderer)
    import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (the GPU and smart mappers)
    from vtkmodules.vtkRenderingVolume import (vtkFixedPointVolumeRayCastMapper,
                                               vtkGPUVolumeRayCastMapper)
    from vtkmodules.vtkRenderingVolumeOpenGL2 import vtkSmartVolumeMapper

    # ---- the volume ------------------------------------------------------------------
    t = time.perf_counter()
    name = a.input.lower()
    keep = []
    if name.endswith(".nii") or name.endswith(".nii.gz"):
        reader = vtkNIFTIImageReader()
        reader.SetFileName(a.input)
        reader.Update()
        image = reader.GetOutput()
        if a.spacing:
            image.SetSpacing(*parse_triple("--spacing", a.spacing, float))
        image.SetOrigin(0, 0, 0)
    else:
        if not a.dims:
            die(1, "--dims is required for raw input")
        dims = parse_triple("--dims", a.dims, int)
        if min(dims) < 1:
            die(1, "--dims: each side must be at least 1")
        size, setter = TYPES[a.type]
        count = dims[0] * dims[1] * dims[2] * size
        try:
            with open(a.input, "rb") as f:
                f.seek(a.header)
                data = f.read(count)
        except OSError as e:
            die(2, f"{a.input}: {e.strerror}")
        if len(data) != count:
            die(2, f"{a.input}: fewer than {a.header} + {count} bytes (check --dims, --type, --header)")
        if size > 1 and a.endian != sys.byteorder:
            swapped = array.array({2: "H", 4: "f"}[size])
            swapped.frombytes(data)
            swapped.byteswap()
            data = swapped.tobytes()
        keep.append(data)
        imp = vtkImageImport()
        getattr(imp, setter)()
        imp.SetNumberOfScalarComponents(1)
        imp.SetWholeExtent(0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1)
        imp.SetDataExtentToWholeExtent()
        imp.SetDataSpacing(*(parse_triple("--spacing", a.spacing, float) if a.spacing else (1, 1, 1)))
        imp.SetDataOrigin(0, 0, 0)
        imp.CopyImportVoidPointer(data, len(data))
        imp.Update()
        image = vtkImageData()
        image.DeepCopy(imp.GetOutput())
        keep.append(imp)
    load_ms = 1e3 * (time.perf_counter() - t)
    dims = image.GetDimensions()
    spacing = image.GetSpacing()
    vmin, vmax = image.GetScalarRange()
    lo = vmin if a.lo is None else a.lo
    hi = vmax if a.hi is None else a.hi
    if not lo < hi:
        die(1, f"the preset range [{lo:g}, {hi:g}] is empty (give --lo below --hi)")

    # ---- transfer function and lighting ---------------------------------------------
    points, quadratic = preset_points(a.preset, lo, hi)
    opacity, colour = vtkPiecewiseFunction(), vtkColorTransferFunction()
    for v, r, g, b, alpha in tf_nodes(points, quadratic):
        opacity.AddPoint(v, alpha)
        colour.AddRGBPoint(v, r, g, b)
    min_spacing = min(spacing)
    prop = vtkVolumeProperty()
    prop.SetScalarOpacity(opacity)
    prop.SetColor(colour)
    prop.SetInterpolationTypeToLinear()
    prop.SetScalarOpacityUnitDistance(min_spacing)
    prop.SetShade(0 if a.no_shading else 1)
    prop.SetAmbient(AMBIENT)
    prop.SetDiffuse(DIFFUSE)
    prop.SetSpecular(SPECULAR)
    prop.SetSpecularPower(SHININESS)

    ren = vtkRenderer()
    ren.SetBackground(0, 0, 0)
    ren.TwoSidedLightingOn()
    ren.AutomaticLightCreationOff()
    total = sum(i for _, i in LIGHTS)
    for (lx, ly, lz), intensity in LIGHTS:
        light = vtkLight()
        light.SetLightTypeToCameraLight()
        light.PositionalOff()
        # Camera-light coordinates: the camera at (0, 0, 1) looking at the origin, x
        # right, y up: octrender's forward z is VTK's -z.
        light.SetPosition(lx, ly, -lz)
        light.SetFocalPoint(0, 0, 0)
        light.SetIntensity(intensity)
        light.SetColor(1, 1, 1)
        light.SetAmbientColor(1 / total, 1 / total, 1 / total)
        ren.AddLight(light)

    # ---- mapper ----------------------------------------------------------------------
    sample_distance = a.step * min_spacing
    if a.mapper == "gpu":
        mapper = vtkGPUVolumeRayCastMapper()
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetSampleDistance(sample_distance)
        mapper.SetImageSampleDistance(1.0)
        mapper.SetUseJittering(0)
    elif a.mapper == "cpu":
        mapper = vtkFixedPointVolumeRayCastMapper()
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetSampleDistance(sample_distance)
        mapper.SetInteractiveSampleDistance(sample_distance)
        mapper.SetImageSampleDistance(1.0)
        mapper.SetLockSampleDistanceToInputSpacing(0)
    else:
        mapper = vtkSmartVolumeMapper()
        mapper.SetRequestedRenderModeToDefault()
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetSampleDistance(sample_distance)
    mapper.SetInputData(image)
    volume = vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)
    ren.AddVolume(volume)

    # ---- view ------------------------------------------------------------------------
    box = [dims[k] * spacing[k] for k in range(3)]
    diameter = math.sqrt(sum(b * b for b in box))
    centre = [0.5 * (dims[k] - 1) * spacing[k] for k in range(3)]
    pixel = diameter / min(width, height)
    # Far enough that VTK's per-fragment eye vectors are all but parallel.
    distance = 100 * diameter
    cam = ren.GetActiveCamera()
    cam.ParallelProjectionOn()
    cam.SetParallelScale(0.5 * height * pixel)

    def place_camera(azimuth):
        az, el = math.radians(azimuth), math.radians(a.elevation)
        towards_eye = (math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el))
        cam.SetFocalPoint(*centre)
        cam.SetPosition(*[centre[k] + distance * towards_eye[k] for k in range(3)])
        # Looking straight down or up: any horizontal up, as octrender's camera.
        cam.SetViewUp(*((0, 0, 1) if abs(towards_eye[2]) < 1 - 1e-9 else (0, 1, 0)))
        cam.OrthogonalizeViewUp()
        cam.SetClippingRange(distance - diameter, distance + diameter)

    rw = vtkRenderWindow()
    rw.SetOffScreenRendering(1)
    rw.SetSize(width, height)
    rw.SetMultiSamples(0)
    rw.AddRenderer(ren)
    rw.SetDesiredUpdateRate(1e-6)  # a still render: no interactive downsampling

    pixels = vtkUnsignedCharArray()
    frame_ms, render_ms, readback_ms, cpu_ms = [], [], [], []
    first_ms = None
    frames = a.warmup + a.runs
    for f in range(-a.warmup, a.runs):
        c0, t0 = time.process_time(), time.perf_counter()
        place_camera(a.azimuth + a.orbit * (f + a.warmup) / frames)
        rw.Render()
        t1 = time.perf_counter()
        rw.GetRGBACharPixelData(0, 0, width - 1, height - 1, 1, pixels)
        t2, c2 = time.perf_counter(), time.process_time()
        if f == -a.warmup:
            first_ms = 1e3 * (t2 - t0)
        if f >= 0:
            frame_ms.append(1e3 * (t2 - t0))
            render_ms.append(1e3 * (t1 - t0))
            readback_ms.append(1e3 * (t2 - t1))
            cpu_ms.append(1e3 * (c2 - c0))
    caps = rw.ReportCapabilities() or ""

    def cap(key):
        for line in caps.splitlines():
            if line.startswith(key):
                return line.split(":", 1)[1].strip()
        return ""

    # The last frame as RGB (VTK's rows are bottom first; the PNG writer knows).
    out = vtkImageData()
    out.SetDimensions(width, height, 1)
    out.GetPointData().SetScalars(pixels)
    rgb = out
    from vtkmodules.vtkImagingCore import vtkImageExtractComponents
    ex = vtkImageExtractComponents()
    ex.SetInputData(rgb)
    ex.SetComponents(0, 1, 2)
    writer = vtkPNGWriter()
    writer.SetInputConnection(ex.GetOutputPort())
    writer.SetFileName(a.output)
    writer.Write()

    if a.mapper == "smart":
        smart_mode = {0: "default", 1: "ray cast (cpu)", 2: "gpu", 3: "undefined",
                      4: "ospray", 5: "anari"}.get(mapper.GetLastUsedRenderMode(), "?")
    else:
        smart_mode = None
    result = {
        "tool": "vtk_render", "vtk": vtkVersion.GetVTKVersion(), "mapper": a.mapper,
        "mapper_class": mapper.GetClassName(), "smart_mode": smart_mode,
        "window_class": rw.GetClassName(), "display": display,
        "gl_renderer": cap("OpenGL renderer string"), "gl_version": cap("OpenGL version string"),
        "lp_num_threads": os.environ.get("LP_NUM_THREADS", f"default ({os.cpu_count()}, one per core)"),
        "vtk_threads": (mapper.GetNumberOfThreads() if a.mapper == "cpu"
                        else vtkMultiThreader.GetGlobalDefaultNumberOfThreads()),
        "input": a.input, "dims": list(dims), "spacing": list(spacing), "value_range": [vmin, vmax],
        "preset": a.preset, "lo": lo, "hi": hi, "size": [width, height], "azimuth": a.azimuth,
        "elevation": a.elevation, "orbit": a.orbit, "step": a.step, "sample_distance": sample_distance,
        "opacity_unit_distance": min_spacing, "shading": not a.no_shading,
        "load_ms": round(load_ms, 3), "first_frame_ms": round(first_ms, 3) if first_ms else None,
        "runs": a.runs, "warmup": a.warmup, "frame_ms": [round(x, 3) for x in frame_ms],
        "frame_ms_median": round(statistics.median(frame_ms), 3),
        "render_ms_median": round(statistics.median(render_ms), 3),
        "readback_ms_median": round(statistics.median(readback_ms), 3),
        "cpu_ms_median": round(statistics.median(cpu_ms), 3),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "image": a.output,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
