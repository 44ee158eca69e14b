// The force law of eq. (1), M nu_dot = F_CC + F_DL + F_rest + F_thrust: a mirror of
// sim/dynamics/hydro.py, term by term and with the same names (and of sim/dynamics/matrices.py for M).
//
// nu = [u, v, w, p, q, r] (body FRD), R the body-to-NED rotation (row-major), n the four
// propeller speeds. The arithmetic is written in the order Python evaluates it, so that the
// two paths agree to rounding (tests/world/test_plugin.py holds them to 1e-10 over 60 s).

#include <math.h>

#include "law.h"

// sim/dynamics/hydro.py::_cross
static void cross(Real res[3], const Real a[3], const Real b[3]) {
  res[0] = a[1] * b[2] - a[2] * b[1];
  res[1] = a[2] * b[0] - a[0] * b[2];
  res[2] = a[0] * b[1] - a[1] * b[0];
}

// sim/dynamics/matrices.py::skew, S(a) b = a x b.
static void skew(Real S[9], const Real a[3]) {
  S[0] = 0.0, S[1] = -a[2], S[2] = a[1];
  S[3] = a[2], S[4] = 0.0, S[5] = -a[0];
  S[6] = -a[1], S[7] = a[0], S[8] = 0.0;
}

// --- sim/dynamics/matrices.py --------------------------------------------------------------------

// inertia_tensor: I_o about the body origin, with Appendix A's product-of-inertia signs.
static void inertia_tensor(Real I[9], const RigidBody* rb) {
  I[0] = rb->I_x, I[1] = -rb->I_xy, I[2] = -rb->I_xz;
  I[3] = -rb->I_xy, I[4] = rb->I_y, I[5] = -rb->I_yz;
  I[6] = -rb->I_xz, I[7] = -rb->I_yz, I[8] = rb->I_z;
}

// rigid_body_mass_matrix: M_RB = [[m 1, -m S(r_G)], [m S(r_G), I_o]].
static void rigid_body_mass_matrix(Real M[36], const RigidBody* rb) {
  const Real m = rb->m;
  const Real r_G[3] = {rb->x_G, rb->y_G, rb->z_G};
  Real S[9], I[9];
  skew(S, r_G);
  inertia_tensor(I, rb);
  for (int k = 0; k < 36; k++) M[k] = 0.0;
  for (int i = 0; i < 3; i++) {
    M[6 * i + i] = m;
    for (int j = 0; j < 3; j++) {
      M[6 * i + 3 + j] = -m * S[3 * i + j];
      M[6 * (3 + i) + j] = m * S[3 * i + j];
      M[6 * (3 + i) + 3 + j] = I[3 * i + j];
    }
  }
}

// added_mass_matrix: M_A = -rho/2 [l^k X_udot ...] (k = 3, 4, 5 by the derivative's kind).
// l3, l4, l5 = l**3, l**4, l**5 (computed once by the caller).
static void added_mass_matrix(Real M_A[36], const AddedMass* a, Real h, Real l3, Real l4,
                              Real l5) {
  Real A[36] = {0};
  A[6 * 0 + 0] = l3 * a->X_udot;
  A[6 * 1 + 1] = l3 * a->Y_vdot;
  A[6 * 1 + 3] = l4 * a->Y_pdot;
  A[6 * 1 + 5] = l4 * a->Y_rdot;
  A[6 * 2 + 2] = l3 * a->Z_wdot;
  A[6 * 2 + 4] = l4 * a->Z_qdot;
  A[6 * 3 + 1] = l4 * a->K_vdot;
  A[6 * 3 + 3] = l5 * a->K_pdot;
  A[6 * 3 + 5] = l5 * a->K_rdot;
  A[6 * 4 + 2] = l4 * a->M_wdot;
  A[6 * 4 + 4] = l5 * a->M_qdot;
  A[6 * 5 + 1] = l4 * a->N_vdot;
  A[6 * 5 + 3] = l5 * a->N_pdot;
  A[6 * 5 + 5] = l5 * a->N_rdot;
  for (int k = 0; k < 36; k++) M_A[k] = -h * A[k];
}

// --- LU with partial pivoting: M is not symmetric (the paper's Y_rdot != N_vdot) ----------
// Row-major 6 x 6, in place; the size is fixed so the compiler unrolls the loops.
int auvsim_positive_definite(const Real M[36]) {
  Real L[36];
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j <= i; j++) {
      Real sum = 0.5 * (M[6 * i + j] + M[6 * j + i]);
      for (int k = 0; k < j; k++) sum -= L[6 * i + k] * L[6 * j + k];
      if (i == j) {
        if (!(sum > 0.0)) return 0;
        L[6 * i + i] = sqrt(sum);
      } else {
        L[6 * i + j] = sum / L[6 * j + j];
      }
    }
  }
  return 1;
}

int auvsim_lu_factor(Real A[36], int piv[6]) {
  for (int k = 0; k < 6; k++) {
    int p = k;
    for (int i = k + 1; i < 6; i++) {
      if (fabs(A[6 * i + k]) > fabs(A[6 * p + k])) p = i;
    }
    piv[k] = p;
    if (A[6 * p + k] == 0.0) return 0;
    if (p != k) {
      for (int j = 0; j < 6; j++) {
        const Real t = A[6 * k + j];
        A[6 * k + j] = A[6 * p + j];
        A[6 * p + j] = t;
      }
    }
    for (int i = k + 1; i < 6; i++) {
      const Real l = A[6 * i + k] /= A[6 * k + k];
      for (int j = k + 1; j < 6; j++) A[6 * i + j] -= l * A[6 * k + j];
    }
  }
  return 1;
}

void auvsim_lu_solve(Real x[6], const Real LU[36], const int piv[6], const Real b[6]) {
  for (int i = 0; i < 6; i++) x[i] = b[i];
  for (int k = 0; k < 6; k++) {
    if (piv[k] != k) {
      const Real t = x[k];
      x[k] = x[piv[k]];
      x[piv[k]] = t;
    }
  }
  for (int i = 1; i < 6; i++) {
    for (int j = 0; j < i; j++) x[i] -= LU[6 * i + j] * x[j];
  }
  for (int i = 5; i >= 0; i--) {
    for (int j = i + 1; j < 6; j++) x[i] -= LU[6 * i + j] * x[j];
    x[i] /= LU[6 * i + i];
  }
}

// --- sim/dynamics/hydro.py::ForceLaw.from_params --------------------------------------------------
int auvsim_force_law(ForceLaw* law, const Numbers* num) {
  const Constants* c = &num->constants;
  const RigidBody* rb = &num->rigid_body;
  const Damping* d = &num->damping;
  const Thrust* t = &num->thrust;
  const Real h = 0.5 * c->rho;
  const Real l2 = pow(c->l, 2), l3 = pow(c->l, 3), l4 = pow(c->l, 4), l5 = pow(c->l, 5);

  Real M_RB[36], M_A[36];
  rigid_body_mass_matrix(M_RB, rb);
  added_mass_matrix(M_A, &num->added_mass, h, l3, l4, l5);
  for (int k = 0; k < 36; k++) law->M[k] = M_RB[k] + M_A[k];
  for (int k = 0; k < 36; k++) law->M_A[k] = M_A[k];
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j < 6; j++) {
      law->M_A_sym[6 * i + j] = 0.5 * (M_A[6 * i + j] + M_A[6 * j + i]);
    }
  }
  for (int k = 0; k < 36; k++) law->M_lu[k] = law->M[k];
  if (!auvsim_lu_factor(law->M_lu, law->M_piv)) return 0;

  law->m = rb->m;
  inertia_tensor(law->I_o, rb);
  law->r_G[0] = rb->x_G, law->r_G[1] = rb->y_G, law->r_G[2] = rb->z_G;
  law->r_B[0] = rb->x_B, law->r_B[1] = rb->y_B, law->r_B[2] = rb->z_B;
  law->W = rb->m * c->g;
  law->B = law->W * rb->B_over_W;

  // F_DL coefficients times rho/2 l^k, with exactly hydro.py's powers of l.
  Damping* dl = &law->dl;
  dl->X_vv = h * l2 * d->X_vv;
  dl->X_ww = h * l2 * d->X_ww;
  dl->X_qq = h * l4 * d->X_qq;
  dl->X_rr = h * l4 * d->X_rr;
  dl->Y_v = h * l2 * d->Y_v;
  dl->Y_vav = h * l2 * d->Y_vav;
  dl->Y_r = h * l3 * d->Y_r;
  dl->Y_rar = h * l4 * d->Y_rar;
  dl->Z_vv = h * l2 * d->Z_vv;
  dl->Z_w = h * l2 * d->Z_w;
  dl->Z_waw = h * l2 * d->Z_waw;
  dl->Z_q = h * l3 * d->Z_q;
  dl->Z_qaq = h * l4 * d->Z_qaq;
  dl->K_v = h * l3 * d->K_v;
  dl->K_r = h * l4 * d->K_r;
  dl->K_rar = h * l5 * d->K_rar;
  dl->K_p = h * l4 * d->K_p;
  dl->M_vv = h * l3 * d->M_vv;
  dl->M_w = h * l3 * d->M_w;
  dl->M_waw = h * l3 * d->M_waw;
  dl->M_q = h * l4 * d->M_q;
  dl->M_qaq = h * l5 * d->M_qaq;
  dl->N_v = h * l3 * d->N_v;
  dl->N_vav = h * l3 * d->N_vav;
  dl->N_r = h * l4 * d->N_r;
  dl->N_rar = h * l5 * d->N_rar;

  // Thrust: rho/2 l^2 [a, b, c, d]_X and rho/2 l^3 [a, b, c, d]_M, _N.
  const Real tX[4] = {t->a_X, t->b_X, t->c_X, t->d_X};
  const Real tM[4] = {t->a_M, t->b_M, t->c_M, t->d_M};
  const Real tN[4] = {t->a_N, t->b_N, t->c_N, t->d_N};
  for (int k = 0; k < 4; k++) {
    law->tX[k] = h * l2 * tX[k];
    law->tM[k] = h * l3 * tM[k];
    law->tN[k] = h * l3 * tN[k];
  }
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
    law->sign_M[i] = t->sign_M[i];
    law->sign_N[i] = t->sign_N[i];
  }
  law->u0 = t->u0;
  law->n0 = t->n0;
  law->n_min = t->n_min;
  law->n_max = t->n_max;
  law->u_low = t->u_low;

  law->coriolis = num->terms.coriolis != 0.0;
  law->damping = num->terms.damping != 0.0;
  law->restoring = num->terms.restoring != 0.0;
  law->thrust = num->terms.thrust != 0.0;
  law->added_mass_coriolis = num->terms.added_mass_coriolis != 0.0;
  return 1;
}

// sim/dynamics/hydro.py::smooth_abs: |u| for |u| >= u_low; below, the even quartic that meets it with
// matching 1st and 2nd derivatives, 3 u_low/8 + 3 u^2/(4 u_low) - u^4/(8 u_low^3). The
// constants 0.375, 0.75, 0.125 are that quartic's own.
Real auvsim_smooth_abs(Real u, Real u_low) {
  const Real a = fabs(u);
  const Real x2 = (u * u) / (u_low * u_low);
  const Real quartic = u_low * (0.375 + 0.75 * x2 - 0.125 * x2 * x2);
  return a >= u_low ? a : quartic;
}

// sim/dynamics/hydro.py::_loads: eq. (10) for each thruster, X_Ti, M_Ti, N_Ti, for saturated n:
// u^2 P(eta - 1) evaluated as s^2 P(e), s = smooth |u|, e = (n u0/n0 - u) / s.
static void loads(Real X[4], Real M[4], Real N[4], const ForceLaw* law, Real u,
                  const Real n[4]) {
  const Real s = auvsim_smooth_abs(u, law->u_low);
  const Real s2 = s * s;
  const Real k = law->u0 / law->n0;
  const Real aX = law->tX[0], bX = law->tX[1], cX = law->tX[2], dX = law->tX[3];
  const Real aM = law->tM[0], bM = law->tM[1], cM = law->tM[2], dM = law->tM[3];
  const Real aN = law->tN[0], bN = law->tN[1], cN = law->tN[2], dN = law->tN[3];
  for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
    const Real e = (n[i] * k - u) / s;
    X[i] = s2 * (aX + e * (bX + e * (cX + e * dX)));
    M[i] = s2 * (aM + e * (bM + e * (cM + e * dM)));
    N[i] = s2 * (aN + e * (bN + e * (cN + e * dN)));
  }
}

// sim/dynamics/hydro.py::generalized_force: F_CC + F_DL + F_rest + F_thrust in the body frame, plus
// `wrench` (NULL: none); `thrust_scale` (NULL: all 1) multiplies each thruster's loads;
// `buoyancy` (NULL: the paper's) replaces B and r_B; `water` (NULL: still water) is the
// current at the vehicle: F_CC takes nu, the hydrodynamic terms nu_r = [v - v_c; omega], and
// M_A [v_c_dot; 0] is added.
void auvsim_generalized_force(Real F[6], const ForceLaw* law, const Real nu[6],
                              const Real R[9], const Real n[AUVSIM_NTHRUSTER],
                              const Real* wrench, const Real* thrust_scale,
                              const Buoyancy* buoyancy, const Water* water) {
  const Real u = nu[0], v = nu[1], w = nu[2], p = nu[3], q = nu[4], r = nu[5];
  const Real ur = water ? u - water->velocity[0] : u;
  const Real vr = water ? v - water->velocity[1] : v;
  const Real wr = water ? w - water->velocity[2] : w;
  for (int i = 0; i < 6; i++) F[i] = 0.0;

  if (law->coriolis) {
    // F_CC = -[m (om x v + om x (om x r_G)); m r_G x (om x v) + om x (I_o om)], which is
    // Appendix A's X_CC ... N_CC written for any centre of gravity and inertia tensor.
    const Real m = law->m;
    const Real om[3] = {p, q, r};
    const Real vel[3] = {u, v, w};
    const Real* rG = law->r_G;
    const Real* I = law->I_o;
    Real oxv[3], oxr[3], oxoxr[3], rxoxv[3], oxIo[3];
    cross(oxv, om, vel);
    cross(oxr, om, rG);
    cross(oxoxr, om, oxr);
    cross(rxoxv, rG, oxv);
    const Real Iom[3] = {
        I[0] * p + I[1] * q + I[2] * r,
        I[3] * p + I[4] * q + I[5] * r,
        I[6] * p + I[7] * q + I[8] * r,
    };
    cross(oxIo, om, Iom);
    for (int i = 0; i < 3; i++) {
      F[i] -= m * (oxv[i] + oxoxr[i]);
      F[3 + i] -= m * rxoxv[i] + oxIo[i];
    }
  }

  if (law->added_mass_coriolis) {
    // -C_A(nu) nu, Kirchhoff form from the symmetric part of M_A (Fossen 2011, eq. 6.43):
    // with [a1; a2] = M_A nu, the force is a1 x om and the moment a1 x v + a2 x om.
    // With a current it is C_A(nu_r) nu_r (Fossen 2011, §8.3).
    const Real nu_r[6] = {ur, vr, wr, p, q, r};
    Real a[6];
    for (int i = 0; i < 6; i++) {
      a[i] = 0.0;
      for (int j = 0; j < 6; j++) a[i] += law->M_A_sym[6 * i + j] * nu_r[j];
    }
    const Real om[3] = {p, q, r};
    const Real vel[3] = {ur, vr, wr};
    Real f[3], g1[3], g2[3];
    cross(f, a, om);
    cross(g1, a, vel);
    cross(g2, a + 3, om);
    for (int i = 0; i < 3; i++) {
      F[i] += f[i];
      F[3 + i] += g1[i] + g2[i];
    }
  }

  if (law->damping) {
    // F_DL of Appendix A, each coefficient already times rho/2 l^k (docs/paper.md), in the
    // velocity relative to the water.
    const Damping* c = &law->dl;
    const Real va = vr * fabs(vr), wa = wr * fabs(wr), qa = q * fabs(q), ra = r * fabs(r);
    F[0] += c->X_vv * vr * vr + c->X_ww * wr * wr + c->X_qq * q * q + c->X_rr * r * r;
    F[1] += c->Y_v * ur * vr + c->Y_vav * va + c->Y_r * ur * r + c->Y_rar * ra;
    F[2] += c->Z_vv * vr * vr + c->Z_w * ur * wr + c->Z_waw * wa + c->Z_q * ur * q +
            c->Z_qaq * qa;
    F[3] += c->K_v * ur * vr + c->K_r * ur * r + c->K_rar * ra + c->K_p * ur * p;
    F[4] += c->M_vv * vr * vr + c->M_w * ur * wr + c->M_waw * wa + c->M_q * ur * q +
            c->M_qaq * qa;
    F[5] += c->N_v * ur * vr + c->N_vav * va + c->N_r * ur * r + c->N_rar * ra;
  }

  if (law->restoring) {
    // Weight W at r_G and buoyancy B at r_B, both along NED z seen in the body frame,
    // (-s theta, c theta s phi, c theta c phi) = the third row of R: Appendix A's F_rest.
    const Real B = buoyancy ? buoyancy->B : law->B;
    const Real* rB = buoyancy ? buoyancy->r_B : law->r_B;
    const Real W = law->W;
    const Real down[3] = {R[6], R[7], R[8]};
    const Real fW[3] = {W * down[0], W * down[1], W * down[2]};
    const Real fB[3] = {-B * down[0], -B * down[1], -B * down[2]};
    Real mW[3], mB[3];
    cross(mW, law->r_G, fW);
    cross(mB, rB, fB);
    for (int i = 0; i < 3; i++) {
      F[i] += fW[i] + fB[i];
      F[3 + i] += mW[i] + mB[i];
    }
  }

  if (law->thrust) {
    // X_thrust = sum X_Ti (along each thruster's axis), M_thrust and N_thrust with the
    // signs of Appendix A, about the body origin. n is saturated to [n_min, n_max] first.
    Real n_sat[AUVSIM_NTHRUSTER], X[4], M[4], N[4];
    for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
      n_sat[i] = fmin(fmax(n[i], law->n_min), law->n_max);
    }
    loads(X, M, N, law, ur, n_sat);  // eq. (10)'s advance ratio: speed through the water
    for (int i = 0; i < AUVSIM_NTHRUSTER; i++) {
      const Real scale = thrust_scale ? thrust_scale[i] : 1.0;
      const Real xs = X[i] * scale;
      const Real* axis = law->thruster_axes[i];
      F[0] += xs * axis[0];
      F[1] += xs * axis[1];
      F[2] += xs * axis[2];
      F[4] += law->sign_M[i] * M[i] * scale;
      F[5] += law->sign_N[i] * N[i] * scale;
    }
  }

  if (water) {
    // The added mass of the water's acceleration: M_A [v_c_dot; 0].
    const Real* a = water->acceleration;
    for (int i = 0; i < 6; i++) {
      const Real* row = law->M_A + 6 * i;
      F[i] += row[0] * a[0] + row[1] * a[1] + row[2] * a[2];
    }
  }

  if (wrench) {
    for (int i = 0; i < 6; i++) F[i] += wrench[i];
  }
}

// sim/dynamics/hydro.py::body_acceleration: nu_dot = M^-1 F of eq. (1), by the LU factors of M.
void auvsim_body_acceleration(Real nu_dot[6], const ForceLaw* law, const Real nu[6],
                              const Real R[9], const Real n[AUVSIM_NTHRUSTER],
                              const Real* wrench, const Real* thrust_scale,
                              const Buoyancy* buoyancy, const Water* water) {
  Real F[6];
  auvsim_generalized_force(F, law, nu, R, n, wrench, thrust_scale, buoyancy, water);
  auvsim_lu_solve(nu_dot, law->M_lu, law->M_piv, F);
}
