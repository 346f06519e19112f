#!/usr/bin/env python3
"""Peer harness: generate, compile, check and time the peers (CasADi SX -> C, SymForce -> C++,
Pinocchio's ABA in C++).

    pip install -r benches/peers/requirements.txt
    python3 benches/peers/run.py [--quick] [--native] [--peers casadi,symforce,pinocchio]
                                 [--params baked,runtime,raw] [--only SUBSTR]

Everything is built under target/peers/ (never in the source tree). For each n, a ring of 256
random on-manifold states is written both as a binary ring file (read by the C harness) and as a
case-JSON array evaluated by `cargo xtask eval --impl reference`. Each peer function is compiled
with the harness, evaluated on the whole ring and compared with the reference (forward dynamics:
max over entries of |a - b| / max(|b|, 1) <= 1e-9; Jacobians: against Richardson-extrapolated
central differences of the reference through the tangent chart, <= 1e-6, and the ambient one also
against differences of the peer's own forward dynamics). Then it is timed. The generated peers
come in three parameter variants (model.VARIANTS: baked, runtime, raw; README.md). Pinocchio
(harness_pinocchio.cc) is checked the same way, plus its model by crba + LDLT; its own rounding
errors on long chains flag the row instead of failing the run (README.md), and a missing
Pinocchio is reported as `SKIPPED pinocchio: <reason>`. One JSON object per line on stdout; the
process exits non-zero, naming the check, if any check fails.
"""

import argparse
import json
import os
import pathlib
import platform
import struct
import subprocess
import sys
import sysconfig
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))
sys.dont_write_bytecode = True  # nothing written into the source tree

import model as M  # noqa: E402

FD_TOL = 1e-9
JAC_TOL = 1e-6
DIR_SUFFIX = {"baked": "", "runtime": "_rt", "raw": "_raw"}
FD_H = 1e-3  # step of the Richardson-extrapolated central differences (error O(h^4))


def log(msg):
    print(msg, file=sys.stderr, flush=True)


def fail(msg):
    log(f"CHECK FAILED: {msg}")
    sys.exit(1)


def rel_err(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        fail(f"shape mismatch {a.shape} vs {b.shape}")
    if not np.all(np.isfinite(a)):
        return float("inf")
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)))


# --- reference --------------------------------------------------------------------------------


def reference_eval(n, states, inputs, tdir, tag):
    """Flat outputs of `cargo xtask eval --impl reference` for the given flat states/inputs."""
    path = tdir / f"cases_{tag}.json"
    cases = [M.case_json(n, s, u) for s, u in zip(states, inputs)]
    path.write_text(json.dumps(cases))
    cmd = [str(xtask_binary()), "eval", "--impl", "reference", str(path)]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"reference evaluation failed ({' '.join(cmd)}):\n{r.stderr[-3000:]}")
    res = json.loads(r.stdout)
    if isinstance(res, dict):
        res = [res]
    return np.array([M.flatten_result(x) for x in res])


_XTASK = []


def xtask_binary():
    """`cargo xtask eval` is `cargo run --release -p xtask --bin xtask -- eval`: build it once
    (cargo may wait for a concurrent build's lock), then call the binary directly."""
    if not _XTASK:
        cmd = ["cargo", "build", "--release", "-p", "xtask", "--bin", "xtask"]
        r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"{' '.join(cmd)} failed:\n{r.stderr[-3000:]}")
        _XTASK.append(ROOT / "target" / "release" / "xtask")
    return _XTASK[0]


def tangent_seed(n, s):
    """d phi(s, delta) / d delta at 0, as an ambient (18 + 6n) x (12 + 4n) matrix, and the input
    identity appended: (22 + 6n) x (16 + 4n)."""
    st = M.unpack_state(list(s), n)
    ns, nt = M.state_dim(n), 12 + 4 * n
    S = np.zeros((ns + 4, nt + 4))
    for k in range(3):
        S[k, k] = 1
        S[3 + k, 3 + k] = 1
        S[15 + k, 9 + k] = 1
        e = np.zeros(3)
        e[k] = 1
        S[6:15, 6 + k] = (np.array(st["R"]) @ M.hat(e)).reshape(9)
    for i in range(n):
        q, w = np.array(st["q"][i]), np.array(st["omega"][i])
        for j, b in enumerate(M.tangent_basis(q)):
            S[18 + 3 * i:21 + 3 * i, 12 + 2 * i + j] = np.cross(b, q)
            S[18 + 3 * n + 3 * i:21 + 3 * n + 3 * i, 12 + 2 * i + j] = np.cross(b, w)
            S[18 + 3 * n + 3 * i:21 + 3 * n + 3 * i, 12 + 2 * n + 2 * i + j] = b
    S[ns:, nt:] = np.eye(4)
    return S


def reference_tangent_jacobians(n, states, inputs, tdir):
    """Richardson-extrapolated central differences of the reference through the exact chart
    (docs/generator.md) at the given states: (k, 6 + 7n, 16 + 4n)."""
    nt = 12 + 4 * n
    pts_s, pts_u = [], []
    for s, u in zip(states, inputs):
        for c in range(nt + 4):
            for sign, step in ((1, FD_H), (-1, FD_H), (1, FD_H / 2), (-1, FD_H / 2)):
                d = np.zeros(nt + 4)
                d[c] = sign * step
                pts_s.append(M.retract(n, s, d[:nt]))
                pts_u.append(u + d[nt:])
    out = reference_eval(n, pts_s, pts_u, tdir, f"n{n}_jacfd")
    out = out.reshape(len(states), nt + 4, 4, -1)
    d1 = (out[:, :, 0] - out[:, :, 1]) / (2 * FD_H)
    d2 = (out[:, :, 2] - out[:, :, 3]) / FD_H
    return np.transpose((4 * d2 - d1) / 3, (0, 2, 1))


# --- building and running ---------------------------------------------------------------------


def write_ring(path, states, inputs, params, nout):
    ring, ns = states.shape
    ss, su = (ns + 7) // 8 * 8, 8
    S = np.zeros((ring, ss))
    S[:, :ns] = states
    U = np.zeros((ring, su))
    U[:, :4] = inputs
    with open(path, "wb") as f:
        f.write(struct.pack("<8q", ring, ns, 4, len(params), nout, ss, su, 0))
        f.write(S.astype("<f8").tobytes())
        f.write(U.astype("<f8").tobytes())
        f.write(np.asarray(params, dtype="<f8").tobytes())


def eigen_include():
    cands = [os.environ.get("EIGEN_INCLUDE", ""),
             str(pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/include/eigen3"),
             "/usr/include/eigen3"]
    for c in cands:
        if c and (pathlib.Path(c) / "Eigen/Core").exists():
            return c
    fail("Eigen headers not found (pip install cmeel-eigen, or set EIGEN_INCLUDE)")


def compile_peer(sources, out, cxx, native):
    flags = ["-O3"] + (["-march=native"] if native else [])
    objs = []
    t0 = time.time()
    for src in sources:
        src = pathlib.Path(src)
        obj = out.parent / (src.name + (".native" if native else "") + ".o")
        if src.suffix == ".c":
            cmd = ["gcc", "-std=c11"] + flags
        else:
            cmd = ["g++", "-std=c++17", "-I", eigen_include(), "-I", str(src.parent)] + flags
        cmd += ["-w", "-c", str(src), "-o", str(obj)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"compile failed: {' '.join(cmd)}\n{r.stderr[-3000:]}")
        objs.append(str(obj))
    harness = HERE / "harness.c"
    hobj = out.parent / ("harness" + ("_cxx" if cxx else "") + (".native" if native else "") + ".o")
    hcmd = (["g++", "-x", "c++"] if cxx else ["gcc", "-std=gnu11"]) + flags
    r = subprocess.run(hcmd + ["-c", str(harness), "-o", str(hobj)], capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"harness compile failed:\n{r.stderr[-3000:]}")
    link = ["g++" if cxx else "gcc", "-o", str(out), str(hobj)] + objs + ["-lm"]
    r = subprocess.run(link, capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"link failed: {' '.join(link)}\n{r.stderr[-3000:]}")
    return time.time() - t0


def run_dump(binary, ring_path, nout, ring):
    dump = binary.parent / (binary.name + ".dump")
    r = subprocess.run([str(binary), "dump", str(ring_path), str(dump)], capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{binary} dump failed: {r.stderr}")
    return np.fromfile(dump, dtype="<f8").reshape(ring, nout)


def run_time(binary, ring_path, seconds, size):
    r = subprocess.run([str(binary), "time", str(ring_path), str(seconds), str(size)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{binary} time failed: {r.stderr}")
    return json.loads(r.stdout)


def densify(values, info):
    J = np.zeros((values.shape[0],) + tuple(info["shape"]))
    J[:, info["rows"], info["cols"]] = values
    return J


# --- main -------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="0.3 s per timing, 4 Jacobian check states")
    ap.add_argument("--seconds", type=float, default=None, help="seconds of samples per timing (2)")
    ap.add_argument("--native", action="store_true", help="also build and time with -march=native")
    ap.add_argument("--peers", default="casadi,symforce,pinocchio",
                    help="comma list: casadi,symforce,pinocchio")
    ap.add_argument("--params", default=",".join(M.VARIANTS),
                    help="comma list of the parameter variants of the generated peers (CasADi, "
                         "SymForce): baked,runtime,raw (default all; Pinocchio is not affected)")
    ap.add_argument("--only", default="", help="run the configurations whose label has SUBSTR")
    ap.add_argument("--no-runtime-params", action="store_true",
                    help="same as --params baked: skip both per-call parameter variants")
    args = ap.parse_args()
    seconds = args.seconds if args.seconds is not None else (0.3 if args.quick else 2.0)
    jac_states = 4 if args.quick else 16
    peers = set(args.peers.split(","))
    variants = ["baked"] if args.no_runtime_params else args.params.split(",")
    for v in variants:
        if v not in M.VARIANTS:
            ap.error(f"unknown parameter variant {v!r} (expected {', '.join(M.VARIANTS)})")
    tdir = ROOT / "target" / "peers"
    tdir.mkdir(parents=True, exist_ok=True)

    configs = []  # (peer, function, n, variant)
    if "casadi" in peers:
        for v in M.VARIANTS:
            configs += [("casadi_sx_c", "forward_dynamics", n, v) for n in (5, 50)]
        configs += [("casadi_sx_c", "jacobian_ambient", n, "baked") for n in (5, 20)]
        for v in ("baked", "raw"):
            configs += [("casadi_sx_c", "jacobian_tangent", n, v) for n in (5, 20)]
    if "symforce" in peers:
        for v in M.VARIANTS:
            configs += [("symforce_cpp", "forward_dynamics", n, v) for n in (5, 50)]
    configs = [c for c in configs if c[3] in variants]
    if "pinocchio" in peers:
        # Pinocchio's model holds the parameters as data: one variant, "runtime".
        configs += [("pinocchio_cpp", "aba", n, "runtime") for n in (5, 50)]
        configs += [("pinocchio_cpp", "aba_derivatives", n, "runtime") for n in (5, 20)]
    label = lambda c: f"{c[0]}/{c[1]}/n{c[2]}/{c[3]}"
    configs = [c for c in configs if args.only in label(c)]

    cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    import casadi
    import symforce
    import peer_pinocchio as PP
    log(f"# {time.strftime('%Y-%m-%d %H:%M:%S %Z')}  {cpu}, {os.cpu_count()} cpus  {gcc}  "
        f"python {platform.python_version()}  casadi {casadi.__version__}  symforce {symforce.__version__}"
        f"  pin {PP.version()}")
    log(f"# load average at start {os.getloadavg()}")
    if any(c[0] == "pinocchio_cpp" for c in configs):
        ok, why = PP.available()
        if not ok:
            log(f"SKIPPED pinocchio: {why}")
            configs = [c for c in configs if c[0] != "pinocchio_cpp"]
    rings, refs, jac_refs = {}, {}, {}
    for c in configs:
        peer, function, n, variant = c
        if n not in rings:
            S, U = M.ring(n)
            rings[n] = (S, U)
            log(f"# reference n = {n}")
            refs[n] = reference_eval(n, S, U, tdir, f"n{n}")
        S, U = rings[n]
        if peer == "pinocchio_cpp":
            run_pinocchio(c, S, U, refs[n], jac_refs, tdir, args.native, seconds, jac_states, label(c))
            continue
        params = M.param_values(variant, n)
        odir = tdir / peer / f"{function}_n{n}{DIR_SUFFIX[variant]}"
        odir.mkdir(parents=True, exist_ok=True)
        t0 = time.time()
        if peer == "casadi_sx_c":
            import peer_casadi as PC
            f, info = PC.build(n, function, variant)
            sources = PC.generate(f, info, odir)
            cxx = False
        else:
            import peer_symforce as PS
            if function != "forward_dynamics":
                continue
            cg, info = PS.build(n, variant)
            sources = PS.generate(cg, info, odir)
            cxx = True
        t_gen = time.time() - t0
        nout = info["nnz"]
        ring_path = odir / "ring.bin"
        write_ring(ring_path, S, U, params, nout)
        row_base = {"peer": peer, "function": function, "n": n, "params": variant}
        for native in ([False, True] if args.native else [False]):
            binary = odir / ("bench_native" if native else "bench")
            t_cc = compile_peer(sources, binary, cxx, native)
            vals = run_dump(binary, ring_path, nout, M.RING)
            extra = {}
            if function == "forward_dynamics":
                err = rel_err(vals, refs[n])
                ok = err <= FD_TOL
            else:
                J = densify(vals, info)
                ensure_jac_ref(jac_refs, n, S, U, jac_states, tdir)
                if function == "jacobian_ambient":
                    Jt = np.stack([J[k] @ tangent_seed(n, S[k]) for k in range(M.RING)])
                    # Own central differences (ambient, off-manifold allowed) of the CasADi
                    # forward dynamics, on the check states.
                    import peer_casadi as PC
                    fd, _ = PC.build(n, "forward_dynamics", variant)
                    own = own_fd_jacobian(fd, S[:jac_states], U[:jac_states], params, variant != "baked")
                    extra["max_abs_rel_err_vs_own_fd"] = rel_err(J[:jac_states], own)
                    extra["coordinates"] = ("ambient: rows [xdd, Omega_dot, omega_dot_i, qdd_i, T_i];"
                                            " cols [x, v, R(9 row-major), Omega, q_i, omega_i, f, M]")
                else:
                    Jt = J
                    extra["coordinates"] = ("tangent (ours): rows [xdd, Omega_dot, omega_dot_i, qdd_i,"
                                            " T_i]; cols [dx, dv, eta, dOmega, xi_i, domega_i, df, dM]")
                err = rel_err(Jt[:jac_states], jac_refs[n])
                ok = err <= JAC_TOL and extra.get("max_abs_rel_err_vs_own_fd", 0.0) <= JAC_TOL
            if not ok:
                fail(f"{label(c)}: error {err:.3g} (own fd {extra.get('max_abs_rel_err_vs_own_fd', 0):.3g})")
            size = 64 if function == "forward_dynamics" else 16
            t = run_time(binary, ring_path, seconds, size)
            row = dict(row_base)
            row.update({
                "target": "native" if native else "x86-64",
                "median_ns": t["median_ns"], "min_ns": t["min_ns"],
                "max_abs_rel_err_vs_reference": err,
            })
            row.update(extra)
            row.update({"shape": info["shape"], "nnz_written": nout,
                        "ops": info.get("instructions"), "samples": t["samples"],
                        "sample_size": t["sample_size"], "gen_s": round(t_gen, 2),
                        "compile_s": round(t_cc, 2)})
            print(json.dumps(row), flush=True)
    log(f"# done {time.strftime('%Y-%m-%d %H:%M:%S %Z')}  load {os.getloadavg()}")


def ensure_jac_ref(jac_refs, n, S, U, jac_states, tdir):
    if n not in jac_refs:
        log(f"# reference tangent Jacobians n = {n} ({jac_states} states)")
        jac_refs[n] = reference_tangent_jacobians(n, S[:jac_states], U[:jac_states], tdir)


# --- Pinocchio ----------------------------------------------------------------------------------

# Pinocchio's link bodies carry a rotational inertia eps_i = PIN_EPS_REL m_i l_i^2 about their
# point mass, about the link axis only (exact for our model, see README.md). Checks: the same
# model's forward dynamics through crba + a dense LDLT solve (`dump ... crba`, not ABA) must match
# the reference to PIN_MODEL_TOL at every n (this checks the model and the coordinate maps), else
# the run fails. ABA's output must match to PIN_TOL and the Jacobian from computeABADerivatives
# to PIN_JAC_TOL; when they do not, the row is still timed but says `"check": "failed ..."`, with
# a WARNING on stderr: Pinocchio's rounding error on this chain grows geometrically with n
# (README.md: ABA ~0.6 at n = 50, its derivatives ~0.1 at n = 20, while crba + LDLT stays
# within 3e-9). PIN_SWEEP: the isotropic regularization eps_i I3 (error O(eps)), per aba row.
PIN_EPS_REL = 1.0
PIN_TOL = 1e-9
PIN_MODEL_TOL = 1e-8
PIN_JAC_TOL = 1e-6
PIN_SWEEP = (1e-4, 1e-6, 1e-8, 1e-10, 1e-12)


def run_pinocchio(c, S, U, ref, jac_refs, tdir, native_too, seconds, jac_states, lab):
    import peer_pinocchio as PP
    peer, function, n, variant = c
    odir = tdir / "pinocchio"
    odir.mkdir(parents=True, exist_ok=True)
    nout = 6 + 6 * n  # [xdd, Omega_dot, omega_dot_i, qdd_i]: ABA gives no tensions
    ring_path = odir / f"ring_n{n}.bin"
    write_ring(ring_path, S, U, PP.params(n, PIN_EPS_REL, PP.AXIAL), nout)
    for native in ([False, True] if native_too else [False]):
        binary, t_cc, why = PP.build(odir, native)
        if binary is None:
            log(f"SKIPPED pinocchio: {why}")
            return
        vals, meta = pin_dump(binary, ring_path, n)
        model_err = rel_err(pin_dump(binary, ring_path, n, crba=True)[0], ref[:, :nout])
        extra = {"crba_ldlt_err_vs_reference": model_err,
                 "state_map_max_abs_err": meta["state_map_max_abs_err"]}
        if not model_err <= PIN_MODEL_TOL:
            fail(f"{lab}: the Pinocchio model (crba + LDLT) disagrees with the reference: {model_err:.3g}")
        if function == "aba":
            err = rel_err(vals, ref[:, :nout])
            sweep = {}
            for eps in PIN_SWEEP:
                path = odir / f"ring_n{n}_iso.bin"
                write_ring(path, S, U, PP.params(n, eps, PP.ISOTROPIC), nout)
                sweep[f"{eps:g}"] = rel_err(pin_dump(binary, path, n)[0], ref[:, :nout])
            extra["isotropic_eps_sweep_err"] = sweep
            tol = PIN_TOL
        else:
            ensure_jac_ref(jac_refs, n, S, U, jac_states, tdir)
            vals = pin_jaccheck(binary, odir, n, S[:jac_states], U[:jac_states])
            err = rel_err(vals, jac_refs[n][:, :nout, :])
            tol = PIN_JAC_TOL
            extra["coordinates"] = ("tangent (ours), tensions left out: rows [xdd, Omega_dot, "
                                    "omega_dot_i, qdd_i]; cols [dx, dv, eta, dOmega, xi_i, domega_i, df, dM]")
        extra["check"] = "passed" if err <= tol else f"failed (> {tol:g})"
        if not err <= tol:
            log(f"WARNING: {lab}: Pinocchio's result is off the reference by {err:.3g} (> {tol:g}); "
                f"its model is right (crba + LDLT agrees at every n), this is {function}'s rounding "
                f"error on this chain (README.md). Timed anyway; the row says check failed.")
        size = 64 if function == "aba" else 16
        r = subprocess.run([str(binary), "time", str(ring_path), str(seconds), str(size), function],
                           capture_output=True, text=True)
        if r.returncode != 0:
            fail(f"{binary} time failed: {r.stderr}")
        t = json.loads(r.stdout)
        row = {"peer": peer, "function": function, "n": n, "params": variant,
               "target": "native" if native else "x86-64",
               "median_ns": t["median_ns"], "min_ns": t["min_ns"],
               "max_abs_rel_err_vs_reference": err}
        row.update(extra)
        row.update({"model": f"free-flyer + {n} spherical joints, link inertia "
                             f"{PIN_EPS_REL:g} m_i l_i^2 e3 e3^T about the point mass",
                    "nq": t["nq"], "nv": t["nv"], "samples": t["samples"],
                    "sample_size": t["sample_size"], "compile_s": round(t_cc, 2)})
        print(json.dumps(row), flush=True)


def pin_dump(binary, ring_path, n, crba=False):
    out = ring_path.with_suffix(".dump")
    r = subprocess.run([str(binary), "dump", str(ring_path), str(out)] + (["crba"] if crba else []),
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{binary} dump failed: {r.stderr}")
    return np.fromfile(out, dtype="<f8").reshape(M.RING, 6 + 6 * n), json.loads(r.stdout)


def pin_jaccheck(binary, odir, n, states, inputs):
    """Our tangent Jacobian (tensions left out) from computeABADerivatives, see jac_check() in
    harness_pinocchio.cc: for each check state, the base state and the chart's +h, -h, +h/2, -h/2
    points of every tangent column."""
    import peer_pinocchio as PP
    nt = 12 + 4 * n
    pts_s, pts_u = [], []
    for s, u in zip(states, inputs):
        pts_s.append(s)
        pts_u.append(u)
        for col in range(nt + 4):
            for step in (FD_H, -FD_H, FD_H / 2, -FD_H / 2):
                d = np.zeros(nt + 4)
                d[col] = step
                pts_s.append(M.retract(n, s, d[:nt]))
                pts_u.append(u + d[nt:])
    path = odir / f"jaccheck_n{n}.bin"
    write_ring(path, np.array(pts_s), np.array(pts_u), PP.params(n, PIN_EPS_REL, PP.AXIAL), 0)
    out = path.with_suffix(".dump")
    r = subprocess.run([str(binary), "jaccheck", str(path), str(out), str(len(states)), repr(FD_H)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail(f"{binary} jaccheck failed: {r.stderr}")
    return np.fromfile(out, dtype="<f8").reshape(len(states), 6 + 6 * n, nt + 4)


def own_fd_jacobian(fd, states, inputs, params, runtime):
    """Richardson central differences of the CasADi forward-dynamics Function (evaluated by
    CasADi's SX virtual machine) in the ambient coordinates [s, u]."""
    ns = states.shape[1]
    res = []
    for s, u in zip(states, inputs):
        x0 = np.concatenate([s, u])
        cols = []
        for k in range(ns + 4):
            vals = []
            for step in (FD_H, -FD_H, FD_H / 2, -FD_H / 2):
                x = x0.copy()
                x[k] += step
                a = [x[:ns], x[ns:]] + ([params] if runtime else [])
                vals.append(np.array(fd(*a)).ravel())
            d1 = (vals[0] - vals[1]) / (2 * FD_H)
            d2 = (vals[2] - vals[3]) / FD_H
            cols.append((4 * d2 - d1) / 3)
        res.append(np.stack(cols, axis=1))
    return np.stack(res)


if __name__ == "__main__":
    main()
