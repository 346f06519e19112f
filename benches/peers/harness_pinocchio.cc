/* Pinocchio peer: the quadrotor and its cable as a Pinocchio model, with a harness that works like
 * harness.c (same ring file, same sampling), built by run.py against the `pin` wheel's headers
 * (header-only: the algorithms are instantiated in this translation unit with run.py's flags).
 *
 * Model: a free-flyer root (the quadrotor: mass m at the joint origin, inertia J about it; the
 * joint frame is our body frame). Link 1 is a spherical joint at the quadrotor's CoM, link i + 1 a
 * spherical joint at the point mass of link i (placement (0, 0, l_i) in joint i's frame). Body i
 * is the point mass m_i at (0, 0, l_i) in its joint frame (rest axis e3) with a rotational
 * inertia eps_i I3 about that point, eps_i = eps_rel m_i l_i^2, which makes the joint-space
 * inertia regular (the spin about the link axis otherwise has zero inertia). Gravity is
 * (0, 0, +g) (our e3 points down). Thrust and moment are the free-flyer's generalized force:
 * tau[0:6] = (0, 0, -f, M) is the wrench on the root expressed in its local (body) frame, which
 * is what an external force (0, 0, -f) and moment M in the body frame at the CoM amount to.
 *
 * State map (ours -> Pinocchio), done once per ring entry before any timing:
 *   q = [x, quat(R) (x, y, z, w), quat(Rj_1), .., quat(Rj_n)],
 *   v = [R^T v, Omega, vj_1, .., vj_n],
 * with R_0 = R, w_0 = R Omega, Rj_i the minimal rotation taking e3 to R_{i-1}^T q_i
 * (Eigen's setFromTwoVectors), R_i = R_{i-1} Rj_i (so q_i = R_i e3), vj_i = R_i^T (omega_i -
 * w_{i-1}) (the spherical joint's velocity is the relative angular velocity in the child frame),
 * w_i = omega_i (no spin about the link: omega_i . q_i = 0).
 *
 * Ring file: as harness.c; params p = [m, J (9, row-major), g, m_1..m_n, l_1..l_n, eps_rel].
 *
 *   harness_pinocchio dump RING OUT [crba]   aba (or crba + LDLT) on every entry; writes our
 *                                            outputs [xdd, Omega_dot, omega_dot_i, qdd_i]
 *                                            (6 + 6n each)
 *   harness_pinocchio jaccheck RING OUT K    the tangent Jacobian of those outputs (ours,
 *                                            docs/generator.md) from computeABADerivatives, see
 *                                            jac_check(); the ring holds K groups of 1 + 4 (16 + 4n)
 *                                            states (base, then +h, -h, +h/2, -h/2 per column)
 *   harness_pinocchio time RING SECONDS SIZE FUNC   FUNC = aba | aba_derivatives; prints JSON
 */
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "pinocchio/algorithm/aba-derivatives.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/algorithm/joint-configuration.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/multibody.hpp"

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Eigen::VectorXd;
namespace pin = pinocchio;

static double now_ns() {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static void read_exact(FILE* f, void* dst, size_t bytes, const char* what) {
  if (fread(dst, 1, bytes, f) != bytes) {
    fprintf(stderr, "ring file: short read (%s)\n", what);
    exit(2);
  }
}

struct Ring {
  size_t ring, ns, np, n;
  std::vector<VectorXd> s, u;
  std::vector<double> p;
};

static Ring read_ring(const char* path) {
  FILE* f = fopen(path, "rb");
  if (!f) {
    perror(path);
    exit(2);
  }
  int64_t h[8];
  read_exact(f, h, sizeof h, "header");
  Ring r;
  r.ring = (size_t)h[0];
  r.ns = (size_t)h[1];
  r.np = (size_t)h[3];
  size_t ss = (size_t)h[5], su = (size_t)h[6];
  r.n = (r.ns - 18) / 6;
  std::vector<double> S(r.ring * ss), U(r.ring * su);
  r.p.resize(r.np);
  read_exact(f, S.data(), S.size() * sizeof(double), "states");
  read_exact(f, U.data(), U.size() * sizeof(double), "inputs");
  read_exact(f, r.p.data(), r.np * sizeof(double), "params");
  fclose(f);
  if (r.np != 13 + 2 * r.n) {
    fprintf(stderr, "expected %zu params, got %zu\n", 13 + 2 * r.n, r.np);
    exit(2);
  }
  for (size_t i = 0; i < r.ring; i++) {
    r.s.push_back(Eigen::Map<VectorXd>(S.data() + i * ss, r.ns));
    r.u.push_back(Eigen::Map<VectorXd>(U.data() + i * su, 4));
  }
  return r;
}

static pin::Model build_model(const std::vector<double>& p, size_t n) {
  pin::Model model;
  double m = p[0], g = p[10], eps_rel = p[11 + 2 * n];
  // 0: isotropic eps_i I3 about the point mass; 1: eps_i e3 e3^T (about the link axis only).
  Matrix3d shape = p[12 + 2 * n] == 0 ? Matrix3d::Identity() : Matrix3d(Vector3d::UnitZ().asDiagonal());
  Matrix3d J;
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) J(r, c) = p[1 + 3 * r + c];
  pin::JointIndex parent = model.addJoint(0, pin::JointModelFreeFlyer(), pin::SE3::Identity(), "quad");
  model.appendBodyToJoint(parent, pin::Inertia(m, Vector3d::Zero(), J), pin::SE3::Identity());
  for (size_t i = 0; i < n; i++) {
    double mi = p[11 + i], li = p[11 + n + i];
    Vector3d at = Vector3d::Zero();
    if (i > 0) at(2) = p[11 + n + i - 1];  // the point mass of link i - 1
    pin::JointIndex id = model.addJoint(parent, pin::JointModelSpherical(),
                                        pin::SE3(Matrix3d::Identity(), at),
                                        "link" + std::to_string(i + 1));
    model.appendBodyToJoint(
        id, pin::Inertia(mi, Vector3d(0, 0, li), eps_rel * mi * li * li * shape),
        pin::SE3::Identity());
    parent = id;
  }
  model.gravity = pin::Motion(Vector3d(0, 0, g), Vector3d::Zero());
  return model;
}

struct PinState {
  VectorXd q, v, tau;
};

/* Ours (flat state s, input u) -> Pinocchio (q, v, tau). */
static PinState to_pinocchio(const pin::Model& model, const VectorXd& s, const VectorXd& u, size_t n) {
  PinState o{VectorXd::Zero(model.nq), VectorXd::Zero(model.nv), VectorXd::Zero(model.nv)};
  Matrix3d R;
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) R(r, c) = s(6 + 3 * r + c);
  Vector3d x = s.segment<3>(0), vel = s.segment<3>(3), Om = s.segment<3>(15);
  Quaterniond qr(R);
  qr.normalize();
  o.q.segment<3>(0) = x;
  o.q.segment<4>(3) = qr.coeffs();
  o.v.segment<3>(0) = R.transpose() * vel;
  o.v.segment<3>(3) = Om;
  Matrix3d Rp = qr.toRotationMatrix();
  Vector3d wp = R * Om;
  for (size_t i = 0; i < n; i++) {
    Vector3d qi = s.segment<3>(18 + 3 * i), wi = s.segment<3>(18 + 3 * n + 3 * i);
    Quaterniond qj;
    qj.setFromTwoVectors(Vector3d::UnitZ(), Rp.transpose() * qi);
    qj.normalize();
    Matrix3d Ri = Rp * qj.toRotationMatrix();
    o.q.segment<4>(7 + 4 * i) = qj.coeffs();
    o.v.segment<3>(6 + 3 * i) = Ri.transpose() * (wi - wp);
    Rp = Ri;
    wp = wi;
  }
  o.tau(2) = -u(0);
  o.tau.segment<3>(3) = u.segment<3>(1);
  return o;
}

/* Our outputs [xdd, Omega_dot, omega_dot_i, qdd_i] from Pinocchio's (q, v, ddq), by second-order
 * forward kinematics: omega_dot_i is the part of link i's angular acceleration perpendicular to
 * q_i (ours is q_i x qdd_i), qdd_i = dw_i x q_i + w_i x (w_i x q_i). */
static VectorXd to_ours(const pin::Model& model, pin::Data& data, const VectorXd& q, const VectorXd& v,
                        const VectorXd& ddq, size_t n) {
  pin::forwardKinematics(model, data, q, v, ddq);
  VectorXd out(6 + 6 * n);
  const Matrix3d& R = data.oMi[1].rotation();
  const pin::Motion &a0 = data.a[1], &v0 = data.v[1];
  out.segment<3>(0) = R * (a0.linear() + v0.angular().cross(v0.linear()));
  out.segment<3>(3) = a0.angular();
  for (size_t i = 0; i < n; i++) {
    const Matrix3d& Ri = data.oMi[2 + i].rotation();
    Vector3d qi = Ri.col(2), w = Ri * data.v[2 + i].angular(), dw = Ri * data.a[2 + i].angular();
    out.segment<3>(6 + 3 * i) = dw - dw.dot(qi) * qi;
    out.segment<3>(6 + 3 * n + 3 * i) = dw.cross(qi) + w.cross(w.cross(qi));
  }
  return out;
}

/* Round-trip check of the state map: q_i, omega_i, x, v, R, Omega recomputed from (q, v). */
static double map_error(const pin::Model& model, pin::Data& data, const VectorXd& s, const PinState& ps,
                        size_t n) {
  pin::forwardKinematics(model, data, ps.q, ps.v);
  double e = 0;
  const Matrix3d& R = data.oMi[1].rotation();
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) e = std::max(e, std::fabs(R(r, c) - s(6 + 3 * r + c)));
  e = std::max(e, (data.oMi[1].translation() - s.segment<3>(0)).lpNorm<Eigen::Infinity>());
  e = std::max(e, (R * data.v[1].linear() - s.segment<3>(3)).lpNorm<Eigen::Infinity>());
  e = std::max(e, (data.v[1].angular() - s.segment<3>(15)).lpNorm<Eigen::Infinity>());
  for (size_t i = 0; i < n; i++) {
    const Matrix3d& Ri = data.oMi[2 + i].rotation();
    e = std::max(e, (Ri.col(2) - s.segment<3>(18 + 3 * i)).lpNorm<Eigen::Infinity>());
    e = std::max(e, (Ri * data.v[2 + i].angular() - s.segment<3>(18 + 3 * n + 3 * i))
                        .lpNorm<Eigen::Infinity>());
  }
  return e;
}

static void write_all(const char* path, const std::vector<VectorXd>& rows) {
  FILE* o = fopen(path, "wb");
  if (!o) {
    perror(path);
    exit(2);
  }
  for (const auto& r : rows) fwrite(r.data(), sizeof(double), r.size(), o);
  fclose(o);
}

/* The tangent Jacobian of our outputs (rows [xdd, Omega_dot, omega_dot_i, qdd_i], columns
 * [dx, dv, eta, dOmega, xi_i, domega_i, df, dM]) at each base state, built from Pinocchio's
 * analytic derivatives: column c is G_x(dP_c) + G_ddq (ddq_dq dq_c + ddq_dv dv_c + Minv dtau_c),
 * where the directions (dq_c, dv_c, dtau_c) of the Pinocchio coordinates and the derivative
 * G_x of the output map at fixed ddq are central differences (h and h/2, Richardson) of the
 * untimed conversions along our chart (the perturbed states come from run.py). Only the
 * coordinate maps are differentiated numerically; the dynamics' derivatives are Pinocchio's. */
static void jac_check(const pin::Model& model, const Ring& r, size_t groups, const char* out_path,
                      double h) {
  size_t n = r.n, nc = 16 + 4 * n, per = 1 + 4 * nc;
  pin::Data data(model), kin(model);
  std::vector<VectorXd> rows;
  for (size_t g = 0; g < groups; g++) {
    const size_t b = g * per;
    PinState p0 = to_pinocchio(model, r.s[b], r.u[b], n);
    pin::computeABADerivatives(model, data, p0.q, p0.v, p0.tau);
    VectorXd ddq0 = pin::aba(model, kin, p0.q, p0.v, p0.tau);
    Eigen::MatrixXd Minv = data.Minv, dq = data.ddq_dq, dv = data.ddq_dv;
    VectorXd y0 = to_ours(model, kin, p0.q, p0.v, ddq0, n);
    Eigen::MatrixXd Jac(6 + 6 * n, nc);
    for (size_t c = 0; c < nc; c++) {
      VectorXd col[2];
      for (int k = 0; k < 2; k++) {
        double step = k == 0 ? h : h / 2;
        PinState pp = to_pinocchio(model, r.s[b + 1 + 4 * c + 2 * k], r.u[b + 1 + 4 * c + 2 * k], n);
        PinState pm = to_pinocchio(model, r.s[b + 2 + 4 * c + 2 * k], r.u[b + 2 + 4 * c + 2 * k], n);
        VectorXd Dq = (pin::difference(model, p0.q, pp.q) - pin::difference(model, p0.q, pm.q)) / (2 * step);
        VectorXd Dv = (pp.v - pm.v) / (2 * step), Dt = (pp.tau - pm.tau) / (2 * step);
        VectorXd Gx = (to_ours(model, kin, pp.q, pp.v, ddq0, n) - to_ours(model, kin, pm.q, pm.v, ddq0, n)) /
                      (2 * step);
        VectorXd dd = dq * Dq + dv * Dv + Minv * Dt;
        VectorXd Gd = to_ours(model, kin, p0.q, p0.v, ddq0 + dd, n) - y0;  // affine in ddq
        col[k] = Gx + Gd;
      }
      Jac.col(c) = (4 * col[1] - col[0]) / 3;
    }
    for (Eigen::Index i = 0; i < Jac.rows(); i++) rows.push_back(Jac.row(i).transpose());
  }
  write_all(out_path, rows);
}

int main(int argc, char** argv) {
  if (argc < 4) {
    fprintf(stderr, "usage: %s dump RING OUT | jaccheck RING OUT K | time RING SECONDS SIZE FUNC\n",
            argv[0]);
    return 2;
  }
  Ring r = read_ring(argv[2]);
  const size_t n = r.n;
  pin::Model model = build_model(r.p, n);
  pin::Data data(model);

  if (strcmp(argv[1], "dump") == 0) {
    /* dump RING OUT [crba]: with "crba", the same model's forward dynamics by the joint-space
     * inertia instead (crba + nonLinearEffects + a dense LDLT solve): a check of the model and
     * the coordinate maps that does not go through ABA's recursion. */
    bool crba = argc >= 5 && strcmp(argv[4], "crba") == 0;
    pin::Data kin(model);
    std::vector<VectorXd> rows;
    double emap = 0;
    for (size_t i = 0; i < r.ring; i++) {
      PinState ps = to_pinocchio(model, r.s[i], r.u[i], n);
      emap = std::max(emap, map_error(model, kin, r.s[i], ps, n));
      VectorXd ddq;
      if (crba) {
        pin::crba(model, data, ps.q);
        data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
        ddq = data.M.ldlt().solve(ps.tau - pin::nonLinearEffects(model, data, ps.q, ps.v));
      } else {
        ddq = pin::aba(model, data, ps.q, ps.v, ps.tau);
      }
      rows.push_back(to_ours(model, kin, ps.q, ps.v, ddq, n));
    }
    write_all(argv[3], rows);
    printf("{\"state_map_max_abs_err\": %.3e, \"nq\": %d, \"nv\": %d}\n", emap, (int)model.nq,
           (int)model.nv);
    return 0;
  }
  if (strcmp(argv[1], "jaccheck") == 0 && argc >= 6) {
    jac_check(model, r, (size_t)atol(argv[4]), argv[3], atof(argv[5]));
    return 0;
  }
  if (strcmp(argv[1], "time") != 0 || argc < 6) {
    fprintf(stderr, "unknown mode\n");
    return 2;
  }
  if (r.ring == 0 || (r.ring & (r.ring - 1)) != 0) {
    fprintf(stderr, "ring size must be a power of two\n");
    return 2;
  }
  double seconds = atof(argv[3]);
  size_t size = (size_t)atol(argv[4]);
  bool derivs = strcmp(argv[5], "aba_derivatives") == 0;
  if (!derivs && strcmp(argv[5], "aba") != 0) {
    fprintf(stderr, "unknown function %s\n", argv[5]);
    return 2;
  }
  std::vector<PinState> ring;
  for (size_t i = 0; i < r.ring; i++) ring.push_back(to_pinocchio(model, r.s[i], r.u[i], n));
  size_t mask = r.ring - 1, cur = 0;

  /* One sample: SIZE calls through the ring (index hidden from the compiler by an empty asm), a
   * memory clobber after each call; the results stay in data (ddq, or ddq_dq / ddq_dv / Minv). */
  auto sample = [&]() {
    for (size_t k = 0; k < size; k++) {
      size_t i = cur;
      __asm__ volatile("" : "+r"(i));
      const PinState& ps = ring[i];
      if (derivs)
        pin::computeABADerivatives(model, data, ps.q, ps.v, ps.tau);
      else
        pin::aba(model, data, ps.q, ps.v, ps.tau);
      __asm__ volatile("" : : "r"(&data) : "memory");
      cur = (cur + 1) & mask;
    }
  };
  double t_end = now_ns() + 0.2e9;
  while (now_ns() < t_end) sample();
  std::vector<double> samples;
  double start = now_ns();
  t_end = start + seconds * 1e9;
  for (;;) {
    double t0 = now_ns();
    sample();
    double t1 = now_ns();
    samples.push_back((t1 - t0) / (double)size);
    if (t1 >= t_end && samples.size() >= 16) break;
  }
  std::sort(samples.begin(), samples.end());
  size_t count = samples.size();
  double median = count % 2 ? samples[count / 2] : 0.5 * (samples[count / 2 - 1] + samples[count / 2]);
  printf("{\"median_ns\": %.3f, \"min_ns\": %.3f, \"max_ns\": %.3f, \"samples\": %zu, "
         "\"sample_size\": %zu, \"calls\": %zu, \"nq\": %d, \"nv\": %d}\n",
         median, samples[0], samples[count - 1], count, size, count * size, (int)model.nq,
         (int)model.nv);
  return 0;
}
