"""The forward dynamics of quadcable, written once over any scalar with + - * and 1/x.

This mirrors `codegen/src/model.rs` (`forward_dynamics_with(.., Fault::None)`) operation for
operation: the O(n) tension formulation (Newton on each point mass; the rod constraints give the
symmetric tridiagonal system `K T = r`, solved by the same twisted factorization from both ends
with one reciprocal per pivot; then the accelerations). Conventions (docs/case-json.md):
e3 points down, gravity `+g e3`, thrust `-f R e3`, `R` body-to-inertial (rows), `Omega` body
frame, `q_i` unit from the quadrotor toward the payload, `omega_i` inertial with
`q_i . omega_i = 0`.

Flat layouts used by every peer (double arrays):

- state `s` (18 + 6n): `[x(3), v(3), R row-major (9), Omega(3), q_1..q_n (3 each),
  omega_1..omega_n (3 each)]`;
- input `u` (4): `[f, M(3)]`;
- output (6 + 7n): `[xdd(3), Omega_dot(3), omega_dot_1..n (3 each), qdd_1..n (3 each),
  T_1..n]` (the order of `Accel::flatten`).

Parameters come in three variants (`VARIANTS`, `traced_params`): Python floats (`baked`: every
parameter-only subexpression is folded at trace time, the counterpart of the hoisting into
`Model::new` of ours, plus the peer's extra freedom to exploit zeros of `J`); symbols of a
runtime parameter vector that holds exactly the parameter-only quantities ours precomputes
(`runtime`: `derived_params`, layout in `param_layout`); or symbols of the physical parameters
`[m, J (9), g, m_1..m_n, l_1..l_n]` with `derived_params` traced on them, so that the
reciprocals, `K_ii` and `J^-1` are computed in every call (`raw`, `raw_param_vector`).
"""

import math

import numpy as np

# The paper's example extended to n links.
M_QUAD = 0.5
J_QUAD = [[0.00557, 0.0, 0.0], [0.0, 0.00557, 0.0], [0.0, 0.0, 0.0105]]
G = 9.81
M_LINK = 0.1
L_LINK = 0.1
RING = 256


def state_dim(n):
    return 18 + 6 * n


def accel_dim(n):
    return 6 + 7 * n


def raw_params(n):
    return {
        "m": M_QUAD,
        "J": [row[:] for row in J_QUAD],
        "g": G,
        "mi": [M_LINK] * n,
        "li": [L_LINK] * n,
    }


def _float_recip(x):
    return 1.0 / x


def inverse3(j, recip=_float_recip):
    """3x3 inverse by cofactors (as `la::inverse`): the adjugate times one reciprocal of the
    determinant. Generic over the scalar (floats by default; `recip` is the scalar's 1/x)."""
    c = [[0.0] * 3 for _ in range(3)]
    for r in range(3):
        for k in range(3):
            r1, r2 = [i for i in range(3) if i != r]
            k1, k2 = [i for i in range(3) if i != k]
            minor = sub(mul(j[r1][k1], j[r2][k2]), mul(j[r1][k2], j[r2][k1]))
            c[r][k] = minor if (r + k) % 2 == 0 else neg(minor)
    det = add(add(mul(j[0][0], c[0][0]), mul(j[0][1], c[0][1])), mul(j[0][2], c[0][2]))
    inv_det = recip(det)
    return [[mul(c[k][r], inv_det) for k in range(3)] for r in range(3)]


def derived_params(p, recip=_float_recip):
    """The parameter-only quantities the model uses (what ours hoists into `Model::new`), from
    the physical parameters `p` (`raw_params` layout). Generic over the scalar: with floats (the
    default) this is the hoisting done once; with symbols of a per-call vector
    (`params_from_raw_vector`) it is the same formulas evaluated inside the traced function,
    at every call (the `raw` variant)."""
    n = len(p["mi"])
    inv_m = recip(p["m"])
    inv_mi = [recip(m) for m in p["mi"]]
    inv_prev = [inv_m] + inv_mi[:-1]
    diag = [add(inv_prev[i], inv_mi[i]) for i in range(n)]
    return {
        "inv_m": inv_m,
        "g": p["g"],
        "inv_mi": inv_mi,
        "li": list(p["li"]),
        "inv_li": [recip(l) for l in p["li"]],
        "diag": diag,
        "inv_diag": [recip(d) for d in diag],
        "J": [row[:] for row in p["J"]],
        "Jinv": inverse3(p["J"], recip),
    }


# The per-call parameter vector of the `raw` variant: the physical parameters as the case JSON
# has them, `[m, J (9, row-major), g, m_1..m_n, l_1..l_n]`.
def raw_param_vector(p):
    out = [p["m"]] + [x for row in p["J"] for x in row] + [p["g"]] + list(p["mi"]) + list(p["li"])
    return np.array(out, dtype=float)


def raw_params_from_vector(pv, n):
    """`raw_params`-shaped dict whose entries are elements of a symbolic raw vector `pv`."""
    v = [pv[i] for i in range(11 + 2 * n)]
    return {"m": v[0], "J": [v[1:4], v[4:7], v[7:10]], "g": v[10],
            "mi": v[11:11 + n], "li": v[11 + n:11 + 2 * n]}


def param_layout(n):
    """(name, count) of the runtime parameter vector, in order."""
    return [
        ("inv_m", 1), ("g", 1), ("inv_mi", n), ("li", n), ("inv_li", n), ("diag", n),
        ("inv_diag", n), ("J", 9), ("Jinv", 9),
    ]


def param_vector(d, n):
    out = []
    for name, count in param_layout(n):
        v = d[name]
        if name in ("J", "Jinv"):
            out.extend(x for row in v for x in row)
        elif count == 1:
            out.append(v)
        else:
            out.extend(v)
    return np.array(out, dtype=float)


def params_from_vector(pv, n):
    """Parameter dict whose entries are elements of a symbolic vector `pv` (indexable)."""
    d, k = {}, 0
    for name, count in param_layout(n):
        vals = [pv[k + i] for i in range(count)]
        k += count
        if name in ("J", "Jinv"):
            d[name] = [vals[0:3], vals[3:6], vals[6:9]]
        elif count == 1:
            d[name] = vals[0]
        else:
            d[name] = vals
    return d


# --- the three parameter variants ------------------------------------------------------------

VARIANTS = ("baked", "runtime", "raw")


def param_values(variant, n):
    """The per-call parameter vector the generated function takes (empty when baked)."""
    if variant == "baked":
        return np.zeros(0)
    if variant == "runtime":
        return param_vector(derived_params(raw_params(n)), n)
    if variant == "raw":
        return raw_param_vector(raw_params(n))
    raise ValueError(variant)


def traced_params(variant, n, pv, recip):
    """The `P` of `forward_dynamics` when tracing: floats (`baked`, `pv` unused), the symbols
    of the runtime vector (`runtime`), or `derived_params` traced on the symbols of the raw
    vector (`raw`: 1/m, 1/m_i, K_ii, 1/K_ii, 1/l_i and J^-1 by cofactors in every call)."""
    if variant == "baked":
        return derived_params(raw_params(n))
    if variant == "runtime":
        return params_from_vector(pv, n)
    if variant == "raw":
        return derived_params(raw_params_from_vector(pv, n), recip)
    raise ValueError(variant)


def unpack_state(s, n):
    """Structured view of a flat state (any indexable of scalars)."""
    v3 = lambda k: [s[k], s[k + 1], s[k + 2]]
    return {
        "x": v3(0),
        "v": v3(3),
        "R": [v3(6), v3(9), v3(12)],
        "Omega": v3(15),
        "q": [v3(18 + 3 * i) for i in range(n)],
        "omega": [v3(18 + 3 * n + 3 * i) for i in range(n)],
    }


def pack_state(st):
    out = list(st["x"]) + list(st["v"]) + [x for row in st["R"] for x in row] + list(st["Omega"])
    for q in st["q"]:
        out.extend(q)
    for w in st["omega"]:
        out.extend(w)
    return out


# --- the model, generic over the scalar -------------------------------------------------------


def _is_num(x, value):
    return isinstance(x, (int, float)) and x == value


def mul(a, b):
    """a * b, dropping exact float zeros and ones (the Rust `Sym` folds these too)."""
    if _is_num(a, 0.0) or _is_num(b, 0.0):
        return 0.0
    if _is_num(a, 1.0):
        return b
    if _is_num(b, 1.0):
        return a
    return a * b


def add(a, b):
    if _is_num(a, 0.0):
        return b
    if _is_num(b, 0.0):
        return a
    return a + b


def sub(a, b):
    if _is_num(b, 0.0):
        return a
    if _is_num(a, 0.0):
        return -b
    return a - b


def neg(a):
    return 0.0 if _is_num(a, 0.0) else -a


def dot(a, b):
    return add(add(mul(a[0], b[0]), mul(a[1], b[1])), mul(a[2], b[2]))


def cross(a, b):
    return [
        sub(mul(a[1], b[2]), mul(a[2], b[1])),
        sub(mul(a[2], b[0]), mul(a[0], b[2])),
        sub(mul(a[0], b[1]), mul(a[1], b[0])),
    ]


def scale(k, a):
    return [mul(k, x) for x in a]


def vadd(a, b):
    return [add(x, y) for x, y in zip(a, b)]


def vsub(a, b):
    return [sub(x, y) for x, y in zip(a, b)]


def mat_vec(m, v):
    return [dot(row, v) for row in m]


def thomas(d, e, r, inv_diag, recip):
    """Twisted factorization of `codegen/src/model.rs::thomas`; pivots that are unmodified
    diagonal entries (parameter-only) take their reciprocal from `inv_diag`."""
    n = len(d)
    p = n // 2
    inv_t, rt = [], []
    for k in range(p):
        if k == 0:
            inv_t.append(inv_diag[0])
            rt.append(r[0])
        else:
            w = mul(e[k - 1], inv_t[k - 1])
            dk = sub(d[k], mul(w, e[k - 1]))
            inv_t.append(recip(dk))
            rt.append(sub(r[k], mul(w, rt[k - 1])))
    below = n - p - 1
    inv_b = [None] * below
    rb = [None] * below
    for k in range(n - 1, p, -1):
        j = k - p - 1
        if k == n - 1:
            inv_b[j] = inv_diag[k]
            rb[j] = r[k]
        else:
            w = mul(e[k], inv_b[j + 1])
            dk = sub(d[k], mul(w, e[k]))
            inv_b[j] = recip(dk)
            rb[j] = sub(r[k], mul(w, rb[j + 1]))
    gamma, rho = d[p], r[p]
    modified = False
    if p > 0:
        w = mul(e[p - 1], inv_t[p - 1])
        gamma = sub(gamma, mul(w, e[p - 1]))
        rho = sub(rho, mul(w, rt[p - 1]))
        modified = True
    if p + 1 < n:
        w = mul(e[p], inv_b[0])
        gamma = sub(gamma, mul(w, e[p]))
        rho = sub(rho, mul(w, rb[0]))
        modified = True
    x = [None] * n
    x[p] = mul(rho, recip(gamma) if modified else inv_diag[p])
    for k in range(p - 1, -1, -1):
        x[k] = mul(sub(rt[k], mul(e[k], x[k + 1])), inv_t[k])
    for k in range(p + 1, n):
        j = k - p - 1
        x[k] = mul(sub(rb[j], mul(e[k - 1], x[k - 1])), inv_b[j])
    return x


def forward_dynamics(P, st, f, moment, recip):
    """Outputs in the flat order `[xdd, Omega_dot, omega_dot_1..n, qdd_1..n, T_1..n]`."""
    n = len(st["q"])
    q, om, R = st["q"], st["omega"], st["R"]
    inv_m, inv_mi = P["inv_m"], P["inv_mi"]
    re3 = [R[0][2], R[1][2], R[2][2]]
    off = [-mul(inv_mi[i], dot(q[i], q[i + 1])) for i in range(n - 1)]
    rhs = [mul(P["li"][i], dot(om[i], om[i])) for i in range(n)]
    rhs[0] = add(rhs[0], mul(mul(inv_m, f), dot(q[0], re3)))
    tension = thomas(P["diag"], off, rhs, P["inv_diag"], recip)

    thrust = scale(-f, re3)
    a_quad = scale(inv_m, vadd(thrust, scale(tension[0], q[0])))
    a_link = []
    for i in range(n):
        pull = scale(-tension[i], q[i]) if i + 1 == n else vsub(
            scale(tension[i + 1], q[i + 1]), scale(tension[i], q[i]))
        a_link.append(scale(inv_mi[i], pull))
    qdd = []
    for i in range(n):
        inboard = a_quad if i == 0 else a_link[i - 1]
        qdd.append(scale(P["inv_li"][i], vsub(a_link[i], inboard)))
    omega_dot = [cross(q[i], qdd[i]) for i in range(n)]
    xdd = [a_quad[0], a_quad[1], add(a_quad[2], P["g"])]

    w = st["Omega"]
    rhs_w = vsub(moment, cross(w, mat_vec(P["J"], w)))
    omega_dot_body = mat_vec(P["Jinv"], rhs_w)

    out = list(xdd) + list(omega_dot_body)
    for v in omega_dot:
        out.extend(v)
    for v in qdd:
        out.extend(v)
    out.extend(tension)
    return out


# --- numerics shared by the harness: ring of states, chart, case JSON ---------------------------


def tangent_basis(q):
    """The documented basis (b1, b2) of the plane perpendicular to unit q (docs/generator.md)."""
    q1, q2, q3 = q
    if q3 >= 0:
        up = 1.0 / (1.0 + q3)
        return (np.array([1 - q1 * q1 * up, -q1 * q2 * up, -q1]),
                np.array([-q1 * q2 * up, 1 - q2 * q2 * up, -q2]))
    dn = 1.0 / (1.0 - q3)
    return (np.array([1 - q1 * q1 * dn, -q1 * q2 * dn, q1]),
            np.array([q1 * q2 * dn, q2 * q2 * dn - 1, -q2]))


def hat(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]], dtype=float)


def exp_so3(w):
    th = float(np.linalg.norm(w))
    K = hat(w)
    if th < 1e-8:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + math.sin(th) / th * K + (1 - math.cos(th)) / th**2 * K @ K


def _rotation(rng):
    """Shoemake's uniform rotation, as verify/src/strategies.rs::rotation."""
    u1, u2, u3 = rng.uniform(0, 1, 3)
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    t2, t3 = 2 * math.pi * u2, 2 * math.pi * u3
    w, x, y, z = a * math.cos(t2), a * math.sin(t2), b * math.sin(t3), b * math.cos(t3)
    nrm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / nrm, x / nrm, y / nrm, z / nrm
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _unit(rng):
    u, t = rng.uniform(0, 1, 2)
    c = 1 - 2 * u
    s = 2 * math.sqrt(max(u * (1 - u), 0.0))
    phi = 2 * math.pi * t
    v = np.array([s * math.cos(phi), s * math.sin(phi), c])
    return v / np.linalg.norm(v)


def ring(n, seed=8):
    """RING random on-manifold states and inputs (flat arrays), with the distributions of
    verify::strategies::state and input_for: x in [-10,10]^3, v and Omega in [-6,6]^3, uniform R,
    uniform q_i, omega_i perpendicular to q_i with |omega_i| uniform in [0, 30] rad/s, f uniform
    in [0, 2] x total weight, M components in +-1e2 max J_kk."""
    rng = np.random.default_rng([seed, n])
    p = raw_params(n)
    weight = (p["m"] + sum(p["mi"])) * p["g"]
    jmax = max(p["J"][k][k] for k in range(3))
    S, U = [], []
    for _ in range(RING):
        st = {
            "x": rng.uniform(-10, 10, 3), "v": rng.uniform(-6, 6, 3), "R": _rotation(rng),
            "Omega": rng.uniform(-6, 6, 3), "q": [], "omega": [],
        }
        for _ in range(n):
            q = _unit(rng)
            r, psi = rng.uniform(0, 30), rng.uniform(0, 2 * math.pi)
            b1, b2 = tangent_basis(q)
            w = (b1 * math.cos(psi) + b2 * math.sin(psi)) * r
            st["q"].append(q)
            st["omega"].append(w - q * q.dot(w))
        S.append(pack_state(st))
        U.append([weight * (1 + rng.uniform(-1, 1))] + list(rng.uniform(-1e2 * jmax, 1e2 * jmax, 3)))
    return np.array(S, dtype=float), np.array(U, dtype=float)


def case_json(n, s, u):
    st = unpack_state(list(map(float, s)), n)
    p = raw_params(n)
    return {
        "params": {"m": p["m"], "J": p["J"], "g": p["g"], "mi": p["mi"], "li": p["li"]},
        "state": {"x": st["x"], "v": st["v"], "R": st["R"], "Omega": st["Omega"],
                  "q": st["q"], "omega": st["omega"]},
        "input": {"f": float(u[0]), "M": [float(x) for x in u[1:4]]},
    }


def flatten_result(r):
    out = list(r["xdd"]) + list(r["Omega_dot"])
    for v in r["omega_dot"]:
        out.extend(v)
    for v in r["qdd"]:
        out.extend(v)
    out.extend(r["tension"])
    return out


def retract(n, s, delta):
    """The chart of docs/generator.md, exactly: tangent delta (12 + 4n) -> flat state."""
    st = unpack_state(list(s), n)
    R = np.array(st["R"])
    out = {
        "x": np.array(st["x"]) + delta[0:3],
        "v": np.array(st["v"]) + delta[3:6],
        "R": R @ exp_so3(delta[6:9]),
        "Omega": np.array(st["Omega"]) + delta[9:12],
        "q": [], "omega": [],
    }
    for i in range(n):
        q, w = np.array(st["q"][i]), np.array(st["omega"][i])
        b1, b2 = tangent_basis(q)
        xi = b1 * delta[12 + 2 * i] + b2 * delta[13 + 2 * i]
        dw = b1 * delta[12 + 2 * n + 2 * i] + b2 * delta[13 + 2 * n + 2 * i]
        E = exp_so3(xi)
        out["q"].append(E @ q)
        out["omega"].append(E @ (w + dw))
    return np.array(pack_state(out))
