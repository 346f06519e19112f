"""SymForce peer: the model of model.py traced with SymForce symbols (symengine backend), generated
with the `symforce.codegen` C++ backend.

`forward_dynamics`: inputs `s` (Matrix (18 + 6n) x 1), `u` (Matrix 4 x 1) and, in the
`runtime` and `raw` parameter variants, `p` (model.traced_params); output `out`
(Matrix (6 + 7n) x 1) through an output pointer
(`Eigen::Matrix<Scalar, 6 + 7n, 1>* const out`), in the flat order of model.py. SymForce runs
its own common-subexpression elimination (`sf.cse`) before printing.
"""

import re

import symforce

symforce.set_symbolic_api("symengine")

import symforce.symbolic as sf  # noqa: E402
from symforce import codegen  # noqa: E402
from symforce.codegen.codegen_config import ZeroEpsilonBehavior  # noqa: E402
from symforce.values import Values  # noqa: E402

import model as M  # noqa: E402


def build(n, variant):
    """(Codegen, info) for forward_dynamics; `variant` is one of model.VARIANTS."""
    ns = M.state_dim(n)
    s = type(sf.Matrix(ns, 1)).symbolic("s")
    u = type(sf.Matrix(4, 1)).symbolic("u")
    inputs = Values(s=s, u=u)
    runtime = variant != "baked"
    npar = len(M.param_values(variant, n))
    if runtime:
        pv = type(sf.Matrix(npar, 1)).symbolic("p")
        inputs["p"] = pv
        P = M.traced_params(variant, n, [pv[i] for i in range(npar)], lambda x: 1 / x)
    else:
        P = M.traced_params(variant, n, None, None)
    st = M.unpack_state([s[i] for i in range(ns)], n)
    out = M.forward_dynamics(P, st, u[0], [u[1], u[2], u[3]], lambda x: 1 / x)
    outputs = Values(out=sf.Matrix([[sf.S(x)] for x in out]))
    name = f"symforce_forward_dynamics_n{n}" + {"baked": "", "runtime": "_rt", "raw": "_raw"}[variant]
    config = codegen.CppConfig(zero_epsilon_behavior=ZeroEpsilonBehavior.ALLOW)
    cg = codegen.Codegen(inputs=inputs, outputs=outputs, config=config, name=name)
    info = {"name": name, "n_in": 3 if runtime else 2, "shape": [M.accel_dim(n), 1],
            "nnz": M.accel_dim(n), "ns": ns, "np": npar if runtime else 0}
    return cg, info


def generate(cg, info, outdir):
    """Writes the generated header and an adapter peer_NAME.cc (peer_eval); returns the sources."""
    data = cg.generate_function(output_dir=outdir, skip_directory_nesting=True)
    files = [str(p) for p in data.generated_files]
    header = [f for f in files if f.endswith(".h")][0]
    text = open(header).read()
    ops = re.search(r"Total ops: (\d+)", text)
    info["instructions"] = int(ops.group(1)) if ops else None
    # The generated function's C++ name (CamelCase of `name`) inside namespace `sym`.
    fname = "".join(w.capitalize() for w in info["name"].split("_"))
    if fname not in text:
        raise RuntimeError(f"{fname} not found in {header}")
    ns, nout = info["ns"], info["shape"][0]
    p_arg = (f"*reinterpret_cast<const Eigen::Matrix<double, {info['np']}, 1>*>(p), "
             if info["n_in"] == 3 else "")
    adapter = f"""// Adapter: the harness's peer_eval() over the SymForce-generated function (a header-only
// template, instantiated and inlined here: one call per evaluation). The ring's 64-byte-aligned
// double blocks are viewed in place as fixed-size Eigen vectors (no copy).
#include <Eigen/Core>
#include "{header}"
extern "C" void peer_eval(const double* s, const double* u, const double* p, double* out) {{
  (void)p;
  sym::{fname}<double>(*reinterpret_cast<const Eigen::Matrix<double, {ns}, 1>*>(s),
      *reinterpret_cast<const Eigen::Matrix<double, 4, 1>*>(u), {p_arg}
      reinterpret_cast<Eigen::Matrix<double, {nout}, 1>*>(out));
}}
"""
    path = outdir / f"peer_{info['name']}.cc"
    path.write_text(adapter)
    return [path]
