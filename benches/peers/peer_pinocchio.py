"""Pinocchio peer: the quadrotor and its cable as a Pinocchio model (harness_pinocchio.cc), timed on
`pinocchio::aba` and `pinocchio::computeABADerivatives`.

Pinocchio comes from the `pin` wheel (cmeel layout: headers and shared libraries under
site-packages/cmeel.prefix). The harness is compiled header-only against those headers with the
same gcc flags as the other peers (plus -DNDEBUG and the Boost.MPL limits Pinocchio's CMake
config exports), so the algorithms are instantiated and optimized in our translation unit. Linking
needs nothing from the wheel; the rpath to its lib/ is set all the same. The binary does not
depend on n (the model is built at start from the parameter vector), so it is compiled once per
target and cached under target/peers/pinocchio/ by a hash of the source, the flags and the version.
"""

import hashlib
import pathlib
import subprocess
import sysconfig
import time

import model as M

HERE = pathlib.Path(__file__).resolve().parent
SOURCE = HERE / "harness_pinocchio.cc"
DEFINES = ["-DNDEBUG", "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
           "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]

# Rotational inertia of each link body about its point mass, eps_i = EPS_REL m_i l_i^2 times
# ISOTROPIC (I3) or AXIAL (e3 e3^T, the link axis only); see README.md.
ISOTROPIC, AXIAL = 0, 1


def prefix():
    cands = []
    try:
        import cmeel  # noqa: F401

        for p in getattr(cmeel, "__path__", []):
            cands.append(pathlib.Path(p).parent / "cmeel.prefix")
    except ImportError:
        pass
    cands.append(pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix")
    for c in cands:
        if (c / "include/pinocchio/algorithm/aba.hpp").exists():
            return c
    return None


def version():
    try:
        from importlib.metadata import version as v

        return v("pin")
    except Exception:  # noqa: BLE001
        return None


def available():
    """(True, '') or (False, reason)."""
    p = prefix()
    if p is None:
        return False, ("Pinocchio headers not found (no site-packages/cmeel.prefix/include/pinocchio;"
                       " pip install -r benches/peers/requirements.txt)")
    if not (p / "include/eigen3/Eigen/Core").exists():
        return False, f"Eigen headers not found under {p}/include/eigen3"
    return True, ""


def params(n, eps_rel, kind):
    """The harness's parameter vector: the raw physical parameters, eps_rel and the kind."""
    return list(M.raw_param_vector(M.raw_params(n))) + [eps_rel, float(kind)]


_FAILED = {}


def build(outdir, native):
    """Compiles (or reuses) the harness; returns (binary, seconds spent compiling, error or None).
    A failed compile is not retried in the same run."""
    if native in _FAILED:
        return None, 0.0, _FAILED[native]
    p = prefix()
    flags = ["-O3"] + (["-march=native"] if native else [])
    cmd = (["g++", "-std=c++17"] + flags + DEFINES + ["-I", str(p / "include"),
           "-I", str(p / "include/eigen3"), "-w", str(SOURCE)])
    binary = outdir / ("bench_native" if native else "bench")
    key = hashlib.sha256((SOURCE.read_text() + " ".join(cmd) + str(version())).encode()).hexdigest()
    stamp = binary.with_suffix(".key")
    if binary.exists() and stamp.exists() and stamp.read_text() == key:
        return binary, 0.0, None
    t0 = time.time()
    full = cmd + ["-o", str(binary), f"-Wl,-rpath,{p / 'lib'}", f"-L{p / 'lib'}", "-lm"]
    r = subprocess.run(full, capture_output=True, text=True)
    if r.returncode != 0:
        _FAILED[native] = f"compile failed: {' '.join(full)}\n{r.stderr[-3000:]}"
        return None, time.time() - t0, _FAILED[native]
    stamp.write_text(key)
    return binary, time.time() - t0, None
