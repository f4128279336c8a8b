"""What both benchmark scripts share: running tools, and saying which machine,
build and commit produced a figure."""
import os
import platform
import subprocess


def run(cmd, **kw):
    return subprocess.run(cmd, check=True, **kw)


def machine():
    cpu = "unknown cpu"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    try:
        load = " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        load = "?"
    return f"{platform.node()}: {cpu}, {os.cpu_count()} cores, {mem:.0f} GiB; load average {load}"


def git_rev(root):
    try:
        rev = subprocess.run(["git", "-C", root, "rev-parse", "--short=12", "HEAD"],
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def build_type(build):
    try:
        with open(os.path.join(build, "CMakeCache.txt")) as f:
            for line in f:
                if line.startswith("CMAKE_BUILD_TYPE:"):
                    return line.split("=", 1)[1].strip() or "(empty)"
    except OSError:
        pass
    return "unknown"


_LOD0 = {}


def full_resolution(octrender):
    """["--lod", "0"] when this octrender has levels of detail (--lod auto is its
    default), else nothing: benchmarks that measure full-resolution rendering pass it,
    so that their figures stay comparable with builds from before the pyramid."""
    if octrender not in _LOD0:
        import re
        import subprocess
        text = subprocess.run([octrender, "render", "--help"], capture_output=True, text=True).stdout
        _LOD0[octrender] = ["--lod", "0"] if re.search(r"(?<![\w-])--lod(?![\w-])", text) else []
    return _LOD0[octrender]



_KEEP_ALPHA = {}


def keep_alpha(octrender):
    """["--background", "transparent"] when this octrender composites its frames over a
    background before writing them (--background, opaque black by default), else
    nothing: benchmarks that compare images (against ground truths, across builds) pass
    it, so that the files keep the renderer's alpha as they did before the flag and
    their figures stay comparable."""
    if octrender not in _KEEP_ALPHA:
        import re
        import subprocess
        text = subprocess.run([octrender, "render", "--help"], capture_output=True, text=True).stdout
        found = re.search(r"(?<![\w-])--background(?![\w-])", text)
        _KEEP_ALPHA[octrender] = ["--background", "transparent"] if found else []
    return _KEEP_ALPHA[octrender]


_FORCE = {}


def force_flag(tool, subcommand=None):
    """["--force"] when this tool (or its SUBCOMMAND, e.g. "render", "truth") lists --force
    in its --help, else nothing: the tools refuse to replace an output that exists without
    it, so benchmarks that write the same paths again pass it, while older builds'
    octrender render and octsample have no --force (and replace outputs anyway)."""
    key = (tool, subcommand)
    if key not in _FORCE:
        import re
        cmd = [tool] + ([subcommand] if subcommand else []) + ["--help"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        _FORCE[key] = ["--force"] if re.search(r"(?<![\w-])--force(?![\w-])", p.stdout + p.stderr) else []
    return _FORCE[key]
