"""CasADi SX peer: the model of model.py traced into an SX graph, generated to C.

Functions (all take `s` (18 + 6n), `u` (4) and, in the `runtime` and `raw` parameter variants,
`p`; see model.traced_params):

- `forward_dynamics`: the 6 + 7n outputs of model.forward_dynamics.
- `jacobian_ambient`: `casadi.jacobian(out, vertcat(s, u))`, the derivative of all 6 + 7n outputs
  with respect to the 18 + 6n ambient state coordinates `[x, v, R(9, row-major), Omega, q_1..q_n,
  omega_1..omega_n]` and the 4 inputs `[f, M]`: a (6 + 7n) x (22 + 6n) matrix, of which the
  generated C writes only the structural nonzeros (CasADi's column-compressed order).
- `jacobian_tangent`: the same outputs differentiated along the tangent coordinates of ours
  (docs/generator.md, 12 + 4n state + 4 input: `[dx, dv, eta, dOmega, xi_i (2 each),
  domega_i (2 each), df, dM]`), i.e. `jacobian(out(phi(s, delta)), delta)` at `delta = 0` with
  the first-order chart `R (I + hat eta)`, `q + xi x q`, `omega + w + xi x omega`; the same
  (6 + 7n) x (16 + 4n) matrix as ours `Model::jacobians_nonzeros` (nonzeros only).
"""

import casadi as ca

import model as M


def _params(n, variant):
    """(symbolic parameter vector or None, the model's P) for `variant` (model.VARIANTS)."""
    if variant == "baked":
        return None, M.traced_params(variant, n, None, None)
    pv = ca.SX.sym("p", len(M.param_values(variant, n)))
    return pv, M.traced_params(variant, n, [pv[i] for i in range(pv.shape[0])], lambda x: 1 / x)


def _fd(P, s_elems, u_elems, n):
    st = M.unpack_state(s_elems, n)
    return M.forward_dynamics(P, st, u_elems[0], u_elems[1:4], lambda x: 1 / x)


def _chart_first_order(s, n, delta):
    """Elements of phi(s, delta) to first order in delta (exact first derivatives at 0)."""
    st = M.unpack_state([s[i] for i in range(s.shape[0])], n)
    d = [delta[i] for i in range(delta.shape[0])]
    R = st["R"]
    eta = d[6:9]
    H = [[0, -eta[2], eta[1]], [eta[2], 0, -eta[0]], [-eta[1], eta[0], 0]]
    Rn = [[R[r][c] + sum(R[r][k] * H[k][c] for k in range(3)) for c in range(3)] for r in range(3)]
    out = {
        "x": [st["x"][k] + d[k] for k in range(3)],
        "v": [st["v"][k] + d[3 + k] for k in range(3)],
        "R": Rn,
        "Omega": [st["Omega"][k] + d[9 + k] for k in range(3)],
        "q": [], "omega": [],
    }
    for i in range(n):
        q, w = st["q"][i], st["omega"][i]
        q1, q2, q3 = q
        up, dn = 1 / (1 + q3), 1 / (1 - q3)
        north = ([1 - q1 * q1 * up, -(q1 * q2 * up), -q1], [-(q1 * q2 * up), 1 - q2 * q2 * up, -q2])
        south = ([1 - q1 * q1 * dn, -(q1 * q2 * dn), q1], [q1 * q2 * dn, q2 * q2 * dn - 1, -q2])
        b1 = [ca.if_else(q3 >= 0, north[0][k], south[0][k]) for k in range(3)]
        b2 = [ca.if_else(q3 >= 0, north[1][k], south[1][k]) for k in range(3)]
        a0, a1 = d[12 + 2 * i], d[13 + 2 * i]
        c0, c1 = d[12 + 2 * n + 2 * i], d[13 + 2 * n + 2 * i]
        xi = [b1[k] * a0 + b2[k] * a1 for k in range(3)]
        dw = [b1[k] * c0 + b2[k] * c1 for k in range(3)]
        xq, xw = M.cross(xi, q), M.cross(xi, w)
        out["q"].append([q[k] + xq[k] for k in range(3)])
        out["omega"].append([w[k] + dw[k] + xw[k] for k in range(3)])
    return M.pack_state(out)


def build(n, kind, variant, cse=True):
    """Returns (casadi.Function, info) for one generated function; `variant` is one of
    model.VARIANTS (`baked`, `runtime`, `raw`)."""
    s = ca.SX.sym("s", M.state_dim(n))
    u = ca.SX.sym("u", 4)
    pv, P = _params(n, variant)
    ue = [u[i] for i in range(4)]
    if kind == "forward_dynamics":
        out = ca.vertcat(*_fd(P, [s[i] for i in range(s.shape[0])], ue, n))
    elif kind == "jacobian_ambient":
        y = ca.vertcat(*_fd(P, [s[i] for i in range(s.shape[0])], ue, n))
        out = ca.jacobian(y, ca.vertcat(s, u))
    elif kind == "jacobian_tangent":
        delta = ca.SX.sym("delta", 12 + 4 * n)
        du = ca.SX.sym("du", 4)
        moved = _chart_first_order(s, n, delta)
        y = ca.vertcat(*_fd(P, moved, [ue[k] + du[k] for k in range(4)], n))
        out = ca.jacobian(y, ca.vertcat(delta, du))
        out = ca.substitute(out, ca.vertcat(delta, du), ca.DM.zeros(16 + 4 * n))
    else:
        raise ValueError(kind)
    if cse:
        out = ca.cse(out)
    ins = [s, u] + ([pv] if pv is not None else [])
    name = f"casadi_{kind}_n{n}" + {"baked": "", "runtime": "_rt", "raw": "_raw"}[variant]
    f = ca.Function(name, ins, [out])
    rows, cols = out.sparsity().get_triplet()
    info = {
        "name": name,
        "n_in": len(ins),
        "shape": list(out.shape),
        "nnz": out.nnz(),
        "rows": list(rows),
        "cols": list(cols),
        "instructions": f.n_instructions(),
        "sz_arg": f.sz_arg(), "sz_res": f.sz_res(), "sz_iw": f.sz_iw(), "sz_w": f.sz_w(),
    }
    return f, info


def generate(f, info, outdir):
    """Writes NAME.c / NAME.h and the adapter peer_NAME.c (void peer_eval(s, u, p, out)), which
    includes NAME.c; returns the sources to compile."""
    name = info["name"]
    cg = ca.CodeGenerator(name + ".c", {"with_header": True})
    cg.add(f)
    cg.generate(str(outdir) + "/")
    args = ["s", "u", "p"][: info["n_in"]]
    adapter = f"""/* Adapter: the harness's peer_eval() over CasADi's calling convention. The generated
 * file is included, so the generated body is inlined here: one call per evaluation. */
#include "{name}.c"
static const casadi_real* arg_[{max(info['sz_arg'], 1)}];
static casadi_real* res_[{max(info['sz_res'], 1)}];
static casadi_int iw_[{max(info['sz_iw'], 1)}];
static casadi_real w_[{max(info['sz_w'], 1)}];
void peer_eval(const double* s, const double* u, const double* p, double* out) {{
  (void)p;
{chr(10).join(f'  arg_[{i}] = {a};' for i, a in enumerate(args))}
  res_[0] = out;
  {name}(arg_, res_, iw_, w_, 0);
}}
"""
    (outdir / f"peer_{name}.c").write_text(adapter)
    return [outdir / f"peer_{name}.c"]
