// Fossen's matrix model, M nu_dot = F: a mirror of sim/dynamics/fossen.py, with the slender
// hull's terms of sim/dynamics/fossen_hull.py and the fins and propellers of
// sim/dynamics/fossen_actuators.py, term by term and with the same names (fossen.h describes
// the block and the law).
//
// nu = [u, v, w, p, q, r] (body FRD, m/s and rad/s), R the body-to-NED rotation (row-major),
// f the actuators' states: the K_T thrusts (N), the F fins' deflections (rad), the P
// propellers' speeds (rev/s). The arithmetic is written in the order Python evaluates it;
// where numpy sums its own way (einsum, matmul, sum's pairwise order) the two differ by
// rounding only (tests/world/test_fossen_native.py holds them together). M nu_dot = F is
// solved by the Cholesky factor of M, computed once by auvsim_fossen_law, where the Python
// multiplies by M^-1, also computed once: the two solutions differ by rounding times M's
// condition number.

#include <math.h>
#include <stdlib.h>

#include "fossen.h"

_Static_assert(AUVSIM_FOSSEN_THRUSTERS == 199, "fossen_native.py::BLOCK_FIELDS's fixed size");

// a x b, as sim/dynamics/fossen.py::_cross (S(a) b) evaluates it.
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

// y = A x for a row-major 6 x 6 A (numpy's einsum "ij,...j->...i").
static void matvec6(Real y[6], const Real A[36], const Real x[6]) {
  for (int i = 0; i < 6; i++) {
    Real s = 0.0;
    for (int j = 0; j < 6; j++) s += A[6 * i + j] * x[j];
    y[i] = s;
  }
}

// numpy's einsum over a contiguous last axis of 3 or 6 sums its products in two lanes, the
// even indices' and the odd ones', each in order, then adds the lanes (numpy 2.x; measured
// bit for bit): the new terms that Python writes with einsum follow it, so that they agree to
// the bit where the rest of the arithmetic does. (The BlueROV2 Heavy's terms keep their
// sequential sums, matvec6, so that its numbers are those they were.)
static Real einsum_dot(const Real* a, const Real* b, int n) {
  Real even = 0.0, odd = 0.0;
  for (int i = 0; i < n; i += 2) even += a[i] * b[i];
  for (int i = 1; i < n; i += 2) odd += a[i] * b[i];
  return even + odd;
}

// numpy's sum of a contiguous array: pairwise, in blocks of at most 128 summed with eight
// accumulators (numpy's pairwise_sum; the numpy documentation of `sum` names the method).
static Real numpy_sum(const Real* a, int n) {
  if (n < 8) {
    Real res = 0.0;
    for (int i = 0; i < n; i++) res += a[i];
    return res;
  }
  if (n <= 128) {
    Real r[8];
    for (int j = 0; j < 8; j++) r[j] = a[j];
    int i = 8;
    for (; i < n - n % 8; i += 8) {
      for (int j = 0; j < 8; j++) r[j] += a[i + j];
    }
    Real res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; i++) res += a[i];
    return res;
  }
  int n2 = n / 2;
  n2 -= n2 % 8;
  return numpy_sum(a, n2) + numpy_sum(a + n2, n - n2);
}

// 0.5 (M + M^T): _momenta's symmetric part.
static void symmetric_part(Real Ms[36], const Real M[36]) {
  for (int i = 0; i < 6; i++) {
    for (int j = 0; j < 6; j++) Ms[6 * i + j] = 0.5 * (M[6 * i + j] + M[6 * j + i]);
  }
}

// --- the matrices ---------------------------------------------------------------------------

// thrust_configuration: column k of T (6 x K) = [a_k; r_k x a_k] (Fossen 2021, §11.2).
static void thrust_configuration(Real* T, int K, const Real* positions_m, const Real* axes) {
  for (int k = 0; k < K; k++) {
    const Real* a = axes + 3 * k;
    Real m[3];
    cross(m, positions_m + 3 * k, a);  // np.cross(r, a)
    for (int i = 0; i < 3; i++) {
      T[K * i + k] = a[i];
      T[K * (3 + i) + k] = m[i];
    }
  }
}

// inertia_about_origin: I_b = I_g - m S(r_G)^2, the parallel-axes theorem (Theorem 3.1).
static void inertia_about_origin(Real I_b[9], Real m, const Real I_g[9], const Real r_G[3]) {
  Real S[9];
  skew(S, r_G);
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) {
      Real SS = 0.0;  // (S @ S)[i, j]
      for (int k = 0; k < 3; k++) SS += S[3 * i + k] * S[3 * k + j];
      I_b[3 * i + j] = I_g[3 * i + j] - m * SS;
    }
  }
}

// rigid_body_mass_matrix: M_RB = [[m 1, -m S(r_G)], [m S(r_G), I_b]] (eq. 3.44).
static void rigid_body_mass_matrix(Real M[36], Real m, const Real I_g[9], const Real r_G[3]) {
  Real S[9], I_b[9];
  skew(S, r_G);
  inertia_about_origin(I_b, m, I_g, r_G);
  for (int k = 0; k < 36; k++) M[k] = 0.0;
  for (int i = 0; i < 3; i++) {
    M[6 * i + i] = m;
    for (int j = 0; j < 3; j++) {
      M[6 * i + 3 + j] = -m * S[3 * i + j];
      M[6 * (3 + i) + j] = m * S[3 * i + j];
      M[6 * (3 + i) + 3 + j] = I_b[3 * i + j];
    }
  }
}

// M = L L^T for a symmetric M (its lower triangle is read); 0 if M is not positive definite.
static int cholesky_factor(Real L[36], const Real M[36]) {
  for (int k = 0; k < 36; k++) L[k] = 0.0;
  for (int j = 0; j < 6; j++) {
    Real d = M[6 * j + j];
    for (int k = 0; k < j; k++) d -= L[6 * j + k] * L[6 * j + k];
    if (!(d > 0.0)) return 0;
    L[6 * j + j] = sqrt(d);
    for (int i = j + 1; i < 6; i++) {
      Real s = M[6 * i + j];
      for (int k = 0; k < j; k++) s -= L[6 * i + k] * L[6 * j + k];
      L[6 * i + j] = s / L[6 * j + j];
    }
  }
  return 1;
}

// x with L L^T x = b: forward substitution, then backward with L^T.
static void cholesky_solve(Real x[6], const Real L[36], const Real b[6]) {
  Real y[6];
  for (int i = 0; i < 6; i++) {
    Real s = b[i];
    for (int k = 0; k < i; k++) s -= L[6 * i + k] * y[k];
    y[i] = s / L[6 * i + i];
  }
  for (int i = 5; i >= 0; i--) {
    Real s = y[i];
    for (int k = i + 1; k < 6; k++) s -= L[6 * k + i] * x[k];
    x[i] = s / L[6 * i + i];
  }
}

// --- the block and the law ------------------------------------------------------------------

int auvsim_fossen_block_size_of(int K, int F, int P, int S) {
  return AUVSIM_FOSSEN_THRUSTERS + 6 * K + AUVSIM_FOSSEN_FIN_SIZE * F +
         AUVSIM_FOSSEN_PROPELLER_SIZE * P + S;
}

int auvsim_fossen_block_size(int K) { return auvsim_fossen_block_size_of(K, 0, 0, 0); }

size_t auvsim_fossen_law_size(int K) {
  return K < 0 ? 0 : sizeof(FossenLaw) + 6 * (size_t)K * sizeof(Real);
}

// A count of the block at `at`, or -1 if it is no whole number in [0, most].
static int block_count(const Real* block, int at, int most) {
  const Real k = block[at];
  // isfinite first: (int) of a NaN or a huge value is undefined; the bound keeps it an int.
  if (!isfinite(k) || k < 0.0 || k != floor(k) || k > (Real)most) return -1;
  return (int)k;
}

int auvsim_fossen_block_counts(int counts[4], const Real* block, int n) {
  if (n < AUVSIM_FOSSEN_THRUSTERS) return AUVSIM_FOSSEN_BAD_SIZE;
  const int room = n - AUVSIM_FOSSEN_THRUSTERS;  // what the variable part may hold at most
  const int at[4] = {AUVSIM_FOSSEN_K, AUVSIM_FOSSEN_FINS, AUVSIM_FOSSEN_PROPELLERS,
                     AUVSIM_FOSSEN_STATIONS};
  for (int i = 0; i < 4; i++) {
    counts[i] = block_count(block, at[i], room);
    if (counts[i] < 0) return AUVSIM_FOSSEN_BAD_SIZE;
  }
  if (auvsim_fossen_block_size_of(counts[0], counts[1], counts[2], counts[3]) != n) {
    return AUVSIM_FOSSEN_BAD_SIZE;
  }
  if (counts[1] > AUVSIM_FOSSEN_MAX_FINS || counts[2] > AUVSIM_FOSSEN_MAX_PROPELLERS ||
      counts[3] > AUVSIM_FOSSEN_MAX_STATIONS) {
    return AUVSIM_FOSSEN_TOO_MANY;
  }
  return AUVSIM_FOSSEN_OK;
}

static int is_switch(Real s) { return s == 0.0 || s == 1.0; }

// The block's switches, each 0 or 1: the terms, and the fixed part's last entries (faded,
// zeroed, hull, formulation); each propeller's advance flag.
static int switches_valid(const Real* block, const int counts[4]) {
  for (int i = 0; i < AUVSIM_FOSSEN_NTERMS; i++) {
    if (!is_switch(block[AUVSIM_FOSSEN_TERMS + i])) return 0;
  }
  for (int i = AUVSIM_FOSSEN_FADED; i < AUVSIM_FOSSEN_THRUSTERS; i++) {
    if (!is_switch(block[i])) return 0;
  }
  const Real* props = block + AUVSIM_FOSSEN_THRUSTERS + 6 * counts[0] +
                      AUVSIM_FOSSEN_FIN_SIZE * counts[1];
  for (int j = 0; j < counts[2]; j++) {
    if (!is_switch(props[AUVSIM_FOSSEN_PROPELLER_SIZE * j + 14])) return 0;
  }
  return 1;
}

static void read_fin(FossenFin* fin, const Real* b) {
  static const Real ex[3] = {1.0, 0.0, 0.0};
  for (int i = 0; i < 3; i++) {
    fin->position_m[i] = b[i];
    fin->axis[i] = b[3 + i];
  }
  fin->area_m2 = b[6];
  fin->lift_slope = b[7];
  fin->drag_slope = b[8];
  fin->limit_rad = b[9];
  cross(fin->lift_dir, fin->axis, ex);  // np.cross(fin.axis, EX)
}

static void read_propeller(FossenPropeller* p, const Real* b) {
  for (int i = 0; i < 3; i++) {
    p->position_m[i] = b[i];
    p->axis[i] = b[3 + i];
  }
  p->diameter_m = b[6];
  p->KT_0 = b[7];
  p->KT_J = b[8];
  p->KQ_0 = b[9];
  p->KQ_J = b[10];
  p->wake_fraction = b[11];
  p->thrust_deduction = b[12];
  p->torque_share = b[13];
  p->ground = b[14] != 0.0;
  p->speed_min = b[15];
  p->speed_max = b[16];
}

// The hull terms and the formulation of the block's fixed part, and the stations S.
static void read_hull(FossenLaw* law, const Real* block, const Real* stations, int S) {
  const Real* on = block + AUVSIM_FOSSEN_HULL;
  const Real* ld = block + AUVSIM_FOSSEN_LIFT_DRAG;
  FossenLiftDrag* l = &law->lift_drag;
  l->on = on[0] != 0.0;
  l->span_m = ld[0], l->area_m2 = ld[1], l->CD_0 = ld[2], l->oswald = ld[3], l->rho = ld[4];
  // LiftDrag.aspect_ratio and .lift_slope (Fossen 2021, eq. 8.221), as Python computes them.
  l->aspect_ratio = l->on ? pow(l->span_m, 2.0) / l->area_m2 : 0.0;
  const Real A = l->aspect_ratio;
  l->lift_slope = l->on ? AUVSIM_PI * A / (1.0 + sqrt(1.0 + pow(A / 2.0, 2.0))) : 0.0;

  const Real* cf = block + AUVSIM_FOSSEN_CROSS_FLOW;
  FossenCrossFlow* c = &law->cross_flow;
  c->on = on[1] != 0.0;
  c->draft_m = cf[0], c->Cd_2D = cf[1], c->strip_m = cf[2], c->rho = cf[3];
  c->S = S;
  for (int i = 0; i < S; i++) c->stations_m[i] = stations[i];

  const Real* lo = block + AUVSIM_FOSSEN_LOW_SPEED;
  FossenLowSpeedDamping* d = &law->low_speed_damping;
  d->on = on[2] != 0.0;
  for (int i = 0; i < 6; i++) {
    d->diagonal[i] = lo[i];
    d->faded[i] = block[AUVSIM_FOSSEN_FADED + i] != 0.0;
  }
  d->fade_rate_s_per_m = lo[6];

  law->zeroed_any = 0;
  for (int i = 0; i < 36; i++) {
    law->zeroed[i] = block[AUVSIM_FOSSEN_ZEROED + i] != 0.0;
    law->zeroed_any |= law->zeroed[i];
  }
  law->relative = block[AUVSIM_FOSSEN_FORMULATION] != 0.0;
  law->heading = block[AUVSIM_FOSSEN_FORMULATION + 1] != 0.0;
  law->rho = block[AUVSIM_FOSSEN_RHO];
}

int auvsim_fossen_law(FossenLaw* law, const Real* block, int n) {
  int counts[4];
  const int sized = auvsim_fossen_block_counts(counts, block, n);
  if (sized != AUVSIM_FOSSEN_OK) return sized;
  const int K = counts[0], F = counts[1], P = counts[2], S = counts[3];
  for (int i = 0; i < n; i++) {
    if (!isfinite(block[i])) return AUVSIM_FOSSEN_NOT_FINITE;
  }
  if (!switches_valid(block, counts)) return AUVSIM_FOSSEN_BAD_SWITCH;
  const Real* s = block + AUVSIM_FOSSEN_TERMS;
  law->K = K;
  law->F = F;
  law->P = P;
  law->terms.coriolis = s[0] != 0.0;
  law->terms.added_mass_coriolis = s[1] != 0.0;
  law->terms.damping = s[2] != 0.0;
  law->terms.restoring = s[3] != 0.0;
  law->terms.thrust = s[4] != 0.0;

  law->mass_kg = block[AUVSIM_FOSSEN_MASS];
  for (int i = 0; i < 9; i++) law->inertia_kg_m2[i] = block[AUVSIM_FOSSEN_INERTIA + i];
  for (int i = 0; i < 3; i++) {
    law->r_G_m[i] = block[AUVSIM_FOSSEN_R_G + i];
    law->r_B_m[i] = block[AUVSIM_FOSSEN_R_B + i];
  }
  law->weight_N = block[AUVSIM_FOSSEN_WEIGHT];
  law->buoyancy_N = block[AUVSIM_FOSSEN_BUOYANCY];
  for (int i = 0; i < 36; i++) {
    law->M_A[i] = block[AUVSIM_FOSSEN_M_A + i];
    law->D_linear[i] = block[AUVSIM_FOSSEN_D_LINEAR + i];
    law->D_quadratic[i] = block[AUVSIM_FOSSEN_D_QUADRATIC + i];
  }
  const Real* positions = block + AUVSIM_FOSSEN_THRUSTERS;
  thrust_configuration(law->T, K, positions, positions + 3 * K);
  const Real* fins = positions + 6 * K;
  for (int j = 0; j < F; j++) read_fin(&law->fins[j], fins + AUVSIM_FOSSEN_FIN_SIZE * j);
  const Real* props = fins + AUVSIM_FOSSEN_FIN_SIZE * F;
  for (int j = 0; j < P; j++) {
    read_propeller(&law->propellers[j], props + AUVSIM_FOSSEN_PROPELLER_SIZE * j);
  }
  read_hull(law, block, props + AUVSIM_FOSSEN_PROPELLER_SIZE * P, S);

  rigid_body_mass_matrix(law->M_RB, law->mass_kg, law->inertia_kg_m2, law->r_G_m);
  symmetric_part(law->M_RB_sym, law->M_RB);
  symmetric_part(law->M_A_sym, law->M_A);
  for (int i = 0; i < 36; i++) law->M[i] = law->M_RB[i] + law->M_A[i];
  // The Python inverts M itself; a Cholesky factor is M's only if M is symmetric to the bit.
  for (int i = 0; i < 6; i++) {
    for (int j = i + 1; j < 6; j++) {
      if (law->M[6 * i + j] != law->M[6 * j + i]) return AUVSIM_FOSSEN_NOT_SYMMETRIC;
    }
  }
  if (!cholesky_factor(law->M_cholesky, law->M)) return AUVSIM_FOSSEN_NOT_POSITIVE_DEFINITE;
  return AUVSIM_FOSSEN_OK;
}

void auvsim_fossen_matrices(const FossenLaw* law, Real M_RB[36], Real M[36],
                            Real M_cholesky[36], Real* T) {
  for (int i = 0; i < 36; i++) {
    M_RB[i] = law->M_RB[i];
    M[i] = law->M[i];
    M_cholesky[i] = law->M_cholesky[i];
  }
  for (int i = 0; i < 6 * law->K; i++) T[i] = law->T[i];
}

// --- the terms ------------------------------------------------------------------------------

// coriolis_term of a symmetric Ms: [omega x a1; v x a1 + omega x a2], [a1; a2] = Ms nu.
static void coriolis_term_sym(Real out[6], const Real Ms[36], const Real nu[6]) {
  Real a[6], f[3], g1[3], g2[3];
  matvec6(a, Ms, nu);
  cross(f, nu + 3, a);
  cross(g1, nu, a);
  cross(g2, nu + 3, a + 3);
  for (int i = 0; i < 3; i++) {
    out[i] = f[i];
    out[3 + i] = g1[i] + g2[i];
  }
}

void auvsim_fossen_coriolis_term(Real out[6], const Real M[36], const Real nu[6]) {
  Real Ms[36];
  symmetric_part(Ms, M);
  coriolis_term_sym(out, Ms, nu);
}

void auvsim_fossen_added_mass_coriolis(Real out[6], const FossenLaw* law, const Real nu_r[6]) {
  if (!law->zeroed_any) {
    coriolis_term_sym(out, law->M_A_sym, nu_r);
    return;
  }
  // coriolis_from_mass: C = [[0, -S(a1)], [-S(a1), -S(a2)]], [a1; a2] = sym(M_A) nu_r, with
  // the zeroed entries set to 0, times nu_r.
  Real a[6], S1[9], S2[9], C[36];
  for (int i = 0; i < 6; i++) a[i] = einsum_dot(law->M_A_sym + 6 * i, nu_r, 6);
  skew(S1, a);
  skew(S2, a + 3);
  for (int k = 0; k < 36; k++) C[k] = 0.0;
  for (int i = 0; i < 3; i++) {
    for (int j = 0; j < 3; j++) {
      C[6 * i + 3 + j] = -S1[3 * i + j];
      C[6 * (3 + i) + j] = -S1[3 * i + j];
      C[6 * (3 + i) + 3 + j] = -S2[3 * i + j];
    }
  }
  for (int k = 0; k < 36; k++) {
    if (law->zeroed[k]) C[k] = 0.0;
  }
  for (int i = 0; i < 6; i++) out[i] = einsum_dot(C + 6 * i, nu_r, 6);  // "...ij,...j->...i"
}

void auvsim_fossen_damping_force(Real out[6], const FossenLaw* law, const Real nu_r[6]) {
  Real lin[6], quad[6], sq[6];
  for (int j = 0; j < 6; j++) sq[j] = fabs(nu_r[j]) * nu_r[j];
  matvec6(lin, law->D_linear, nu_r);
  matvec6(quad, law->D_quadratic, sq);
  for (int i = 0; i < 6; i++) out[i] = -(lin[i] + quad[i]);
}

// U_r^2 = u_r^2 + v_r^2 + w_r^2, in Python's order.
static Real speed_squared(const Real v[3]) { return v[0] * v[0] + v[1] * v[1] + v[2] * v[2]; }

void auvsim_fossen_lift_drag_force(Real out[6], const FossenLaw* law, const Real nu_r[6]) {
  // The hull as a wing at the angle of attack alpha = atan2(w_r, u_r) (Fossen 2021, §8.4.2).
  const FossenLiftDrag* p = &law->lift_drag;
  const Real alpha = atan2(nu_r[2], nu_r[0]);
  const Real U2 = speed_squared(nu_r);
  const Real A = p->aspect_ratio;
  const Real CL = p->lift_slope * alpha;
  const Real CD = p->CD_0 + CL * CL / (AUVSIM_PI * p->oswald * A);
  const Real q = 0.5 * p->rho * U2 * p->area_m2;
  const Real drag = q * CD, lift = q * CL;
  for (int i = 0; i < 6; i++) out[i] = 0.0;
  out[0] = cos(alpha) * (-drag) - sin(alpha) * (-lift);
  out[2] = sin(alpha) * (-drag) + cos(alpha) * (-lift);
}

void auvsim_fossen_cross_flow_force(Real out[6], const FossenLaw* law, const Real nu_r[6]) {
  // Strip theory's cross-flow drag in sway and yaw (Fossen 2021, eq. 6.127).
  const FossenCrossFlow* p = &law->cross_flow;
  const Real v = nu_r[1], r = nu_r[5];
  const Real k = -0.5 * p->rho * p->draft_m * p->Cd_2D * p->strip_m;
  Real ucf[AUVSIM_FOSSEN_MAX_STATIONS], moment[AUVSIM_FOSSEN_MAX_STATIONS];
  for (int i = 0; i < p->S; i++) {
    const Real x = p->stations_m[i];
    const Real rel = v + x * r;
    ucf[i] = fabs(rel) * rel;
    moment[i] = x * ucf[i];
  }
  for (int i = 0; i < 6; i++) out[i] = 0.0;
  out[1] = k * numpy_sum(ucf, p->S);
  out[5] = k * numpy_sum(moment, p->S);
}

void auvsim_fossen_low_speed_damping_force(Real out[6], const FossenLaw* law,
                                           const Real nu_r[6]) {
  // D's faded entries times exp(-fade_rate U_r), U_r the speed through the water.
  const FossenLowSpeedDamping* p = &law->low_speed_damping;
  const Real U_r = sqrt(speed_squared(nu_r));
  const Real fade = exp(-p->fade_rate_s_per_m * U_r);
  for (int i = 0; i < 6; i++) {
    const Real d = p->faded[i] ? p->diagonal[i] * fade : p->diagonal[i];
    out[i] = -d * nu_r[i];
  }
}

void auvsim_fossen_hull_force(Real out[6], const FossenLaw* law, const Real nu_r[6]) {
  Real term[6];
  for (int i = 0; i < 6; i++) out[i] = 0.0;
  if (law->lift_drag.on) {
    auvsim_fossen_lift_drag_force(term, law, nu_r);
    for (int i = 0; i < 6; i++) out[i] += term[i];
  }
  if (law->cross_flow.on) {
    auvsim_fossen_cross_flow_force(term, law, nu_r);
    for (int i = 0; i < 6; i++) out[i] += term[i];
  }
  if (law->low_speed_damping.on) {
    auvsim_fossen_low_speed_damping_force(term, law, nu_r);
    for (int i = 0; i < 6; i++) out[i] += term[i];
  }
}

void auvsim_fossen_restoring_force(Real out[6], const FossenLaw* law, const Real R[9]) {
  // NED z in the body frame, R^T e_z = R[2, :]; (W r_G - B r_B) x k is both moments at once.
  const Real* down = R + 6;
  const Real W = law->weight_N, B = law->buoyancy_N;
  Real lever[3], moment[3];
  for (int i = 0; i < 3; i++) lever[i] = W * law->r_G_m[i] - B * law->r_B_m[i];
  cross(moment, lever, down);
  for (int i = 0; i < 3; i++) {
    out[i] = -((W - B) * down[i]);
    out[3 + i] = -moment[i];
  }
}

void auvsim_fossen_thrust_force(Real out[6], const FossenLaw* law, const Real* f) {
  const int K = law->K;
  for (int i = 0; i < 6; i++) {
    Real s = 0.0;
    for (int k = 0; k < K; k++) s += law->T[K * i + k] * f[k];
    out[i] = s;
  }
}

// np.clip(x, lo, hi) of a finite x.
static Real clip(Real x, Real lo, Real hi) { return x < lo ? lo : (x > hi ? hi : x); }

void auvsim_fossen_fin_force(Real out[6], const FossenLaw* law, const Real* delta,
                             const Real nu_r[6]) {
  // Lift and drag from the flow in the fin's plane, at the fin (Fossen 2021, §8.4.2):
  // F = q (CL_delta delta (a x e_x) - CD_delta delta^2 e_x), q = 1/2 rho U_f^2 A.
  for (int i = 0; i < 6; i++) out[i] = 0.0;
  const Real* v = nu_r;
  const Real speed2 = einsum_dot(v, v, 3);
  for (int j = 0; j < law->F; j++) {
    const FossenFin* fin = &law->fins[j];
    const Real d = clip(delta[j], -fin->limit_rad, fin->limit_rad);
    const Real along = v[0] * fin->axis[0] + v[1] * fin->axis[1] + v[2] * fin->axis[2];
    const Real q = 0.5 * law->rho * (speed2 - along * along) * fin->area_m2;
    const Real lift = q * fin->lift_slope * d, drag = q * fin->drag_slope * (d * d);
    Real F[3], moment[3];
    for (int i = 0; i < 3; i++) F[i] = lift * fin->lift_dir[i] - drag * (i == 0 ? 1.0 : 0.0);
    cross(moment, fin->position_m, F);
    for (int i = 0; i < 3; i++) {
      out[i] += F[i];
      out[3 + i] += moment[i];
    }
  }
}

// propeller_thrust_torque: the open-water thrust T (N, per rho) and torque Q (N m, per rho)
// at speed n (rev/s, clamped to the limits) and advance speed V_a (m/s) (Fossen 2021, §9.1).
static void propeller_thrust_torque(Real* T, Real* Q, const FossenPropeller* p, Real n,
                                    Real advance_mps) {
  n = clip(n, p->speed_min, p->speed_max);
  const Real D = p->diameter_m;
  const Real an = fabs(n);
  const Real j_term = n > 0.0 ? (advance_mps / D) * an : 0.0;
  *T = pow(D, 4.0) * (p->KT_0 * an * n + p->KT_J * j_term);
  *Q = pow(D, 5.0) * (p->KQ_0 * an * n + p->KQ_J * j_term);
}

void auvsim_fossen_propeller_force(Real out[6], const FossenLaw* law, const Real* n,
                                   const Real nu[6], const Real nu_r[6]) {
  for (int i = 0; i < 6; i++) out[i] = 0.0;
  for (int j = 0; j < law->P; j++) {
    const FossenPropeller* p = &law->propellers[j];
    const Real* v = p->ground ? nu : nu_r;
    const Real U = sqrt(einsum_dot(v, v, 3));
    Real T, Q;
    propeller_thrust_torque(&T, &Q, p, n[j], (1.0 - p->wake_fraction) * U);
    const Real thrust = law->rho * (1.0 - p->thrust_deduction) * T;
    const Real torque = law->rho * p->torque_share * Q;
    Real F[3], moment[3];
    for (int i = 0; i < 3; i++) F[i] = thrust * p->axis[i];
    cross(moment, p->position_m, F);
    for (int i = 0; i < 3; i++) {
      out[i] += F[i];
      out[3 + i] += moment[i] + torque * p->axis[i];
    }
  }
}

void auvsim_fossen_actuator_force(Real out[6], const FossenLaw* law, const Real* f,
                                  const Real nu[6], const Real nu_r[6]) {
  if (law->F == 0 && law->P == 0) {  // told_thrust: tau = T f
    auvsim_fossen_thrust_force(out, law, f);
    return;
  }
  Real term[6];
  for (int i = 0; i < 6; i++) out[i] = 0.0;
  if (law->K) {
    auvsim_fossen_thrust_force(term, law, f);
    for (int i = 0; i < 6; i++) out[i] += term[i];
  }
  if (law->F) {
    auvsim_fossen_fin_force(term, law, f + law->K, nu_r);
    for (int i = 0; i < 6; i++) out[i] += term[i];
  }
  if (law->P) {
    auvsim_fossen_propeller_force(term, law, f + law->K + law->F, nu, nu_r);
    for (int i = 0; i < 6; i++) out[i] += term[i];
  }
}

// The limits [lo, hi] of servo actuator k >= K_T (a fin's angle, a propeller's speeds).
static void servo_limits(Real* lo, Real* hi, const FossenLaw* law, int k) {
  const int j = k - law->K;
  if (j < law->F) {
    *lo = -law->fins[j].limit_rad;
    *hi = law->fins[j].limit_rad;
  } else {
    *lo = law->propellers[j - law->F].speed_min;
    *hi = law->propellers[j - law->F].speed_max;
  }
}

void auvsim_fossen_actuator_states(Real* out, const FossenLaw* law, const Real* start,
                                   const Real* command, const Real* tau, const Real* decay) {
  const int K = law->K + law->F + law->P;
  for (int k = 0; k < K; k++) {
    const Real c = command[k];
    if (k < law->K) {  // a thruster: the exact lag of its (saturated) command
      out[k] = tau[k] > 0.0 ? c + (start[k] - c) * decay[k] : c;
      continue;
    }
    // a servo: clamp(c + (clamp(p0) - c) exp(-t / tau)), the command itself where tau = 0
    Real lo, hi;
    servo_limits(&lo, &hi, law, k);
    const Real p0 = clip(start[k], lo, hi);
    out[k] = clip(tau[k] > 0.0 ? c + (p0 - c) * decay[k] : c, lo, hi);
  }
}

void auvsim_fossen_servo_positions_mixed(Real* out, const FossenLaw* law, const Real* start,
                                         const Real* command, const Real* tau,
                                         Real elapsed_s) {
  // A test's entry point (the plugin keeps its factors): the factors on the heap.
  const int K = law->K + law->F + law->P;
  Real* decay = malloc(sizeof(Real) * (size_t)(K > 0 ? K : 1));
  if (!decay) return;
  for (int k = 0; k < K; k++) decay[k] = tau[k] > 0.0 ? exp(-elapsed_s / tau[k]) : 0.0;
  auvsim_fossen_actuator_states(out, law, start, command, tau, decay);
  free(decay);
}

void auvsim_fossen_constant_current(Water* out, const Real R[9], const Real nu[6],
                                    const Real v_c_ned[3]) {
  // v_c_b = R^T v_c; its rate along the motion -omega x v_c_b (R_dot = R S(omega)).
  for (int i = 0; i < 3; i++) {
    out->velocity[i] = R[i] * v_c_ned[0] + R[3 + i] * v_c_ned[1] + R[6 + i] * v_c_ned[2];
  }
  Real oxv[3];
  cross(oxv, nu + 3, out->velocity);
  for (int i = 0; i < 3; i++) out->acceleration[i] = -oxv[i];
}

void auvsim_fossen_heading_current(Water* out, const Real R[9], const Real nu[6],
                                   const Real v_c_ned[3], const Real* v_c_rate_ned) {
  // v_c_b = R_z(psi)^T [c_N, c_E, 0], its rate R_z(psi)^T c_dot - r e_z x v_c_b (PVS's
  // remus100.py: roll and pitch ignored), psi = atan2(R[1, 0], R[0, 0]).
  const Real psi = atan2(R[3], R[0]);
  const Real c = cos(psi), s = sin(psi);
  const Real cn = v_c_ned[0], ce = v_c_ned[1];
  const Real u_c = c * cn + s * ce;
  const Real v_c = -s * cn + c * ce;
  const Real r = nu[5];
  Real du = r * v_c, dv = -r * u_c;
  if (v_c_rate_ned) {
    const Real rn = v_c_rate_ned[0], re = v_c_rate_ned[1];
    du = du + c * rn + s * re;
    dv = dv - s * rn + c * re;
  }
  out->velocity[0] = u_c, out->velocity[1] = v_c, out->velocity[2] = 0.0;
  out->acceleration[0] = du, out->acceleration[1] = dv, out->acceleration[2] = 0.0;
}

void auvsim_fossen_water_of(Water* out, const FossenLaw* law, const Real R[9],
                            const Real nu[6], const Real v_c_ned[3],
                            const Real* v_c_rate_ned) {
  if (law->heading) {
    auvsim_fossen_heading_current(out, R, nu, v_c_ned, v_c_rate_ned);
    return;
  }
  auvsim_fossen_constant_current(out, R, nu, v_c_ned);
  if (!v_c_rate_ned) return;
  for (int i = 0; i < 3; i++) {  // + R^T c_dot
    const Real turned =
        R[i] * v_c_rate_ned[0] + R[3 + i] * v_c_rate_ned[1] + R[6 + i] * v_c_rate_ned[2];
    out->acceleration[i] = out->acceleration[i] + turned;
  }
}

void auvsim_fossen_generalized_force(Real F[6], const FossenLaw* law, const Real R[9],
                                     const Real nu[6], const Real* f, const Water* water,
                                     const Real* wrench) {
  Real nu_r[6], term[6];
  for (int i = 0; i < 6; i++) {
    F[i] = 0.0;
    nu_r[i] = nu[i];
  }
  if (water) {
    // nu_r = nu - [v_c_b; 0]; M_A nu_r_dot = M_A nu_dot - M_A nu_c_dot: the water's rate
    // moves to the right (all of M's where the rigid body is written in nu_r too).
    const Real nu_c_dot[6] = {water->acceleration[0], water->acceleration[1],
                              water->acceleration[2], 0.0, 0.0, 0.0};
    for (int i = 0; i < 3; i++) nu_r[i] = nu[i] - water->velocity[i];
    matvec6(term, law->relative ? law->M : law->M_A, nu_c_dot);
    for (int i = 0; i < 6; i++) F[i] += term[i];
  }
  if (law->terms.thrust && f) {
    auvsim_fossen_actuator_force(term, law, f, nu, nu_r);
    for (int i = 0; i < 6; i++) F[i] += term[i];
  }
  if (law->terms.coriolis) {
    coriolis_term_sym(term, law->M_RB_sym, law->relative ? nu_r : nu);  // C_RB nu
    for (int i = 0; i < 6; i++) F[i] -= term[i];
  }
  if (law->terms.added_mass_coriolis) {
    auvsim_fossen_added_mass_coriolis(term, law, nu_r);  // C_A(nu_r) nu_r
    for (int i = 0; i < 6; i++) F[i] -= term[i];
  }
  if (law->terms.damping) {
    auvsim_fossen_damping_force(term, law, nu_r);
    for (int i = 0; i < 6; i++) F[i] += term[i];
    if (law->lift_drag.on || law->cross_flow.on || law->low_speed_damping.on) {
      auvsim_fossen_hull_force(term, law, nu_r);
      for (int i = 0; i < 6; i++) F[i] += term[i];
    }
  }
  if (law->terms.restoring) {
    auvsim_fossen_restoring_force(term, law, R);
    for (int i = 0; i < 6; i++) F[i] -= term[i];
  }
  if (wrench) {
    for (int i = 0; i < 6; i++) F[i] += wrench[i];
  }
}

void auvsim_fossen_accelerations(Real nu_dot[6], const FossenLaw* law, const Real R[9],
                                 const Real nu[6], const Real* f, const Water* water,
                                 const Real* wrench) {
  Real F[6];
  auvsim_fossen_generalized_force(F, law, R, nu, f, water, wrench);
  cholesky_solve(nu_dot, law->M_cholesky, F);
}

int auvsim_fossen_block_accelerations(Real nu_dot[6], const Real* block, int n,
                                      const Real R[9], const Real nu[6], const Real* f,
                                      const Real* v_c_ned) {
  int counts[4];
  const int sized = auvsim_fossen_block_counts(counts, block, n);
  if (sized != AUVSIM_FOSSEN_OK) return sized;
  FossenLaw* law = malloc(auvsim_fossen_law_size(counts[0]));
  if (!law) return AUVSIM_FOSSEN_NO_MEMORY;
  const int status = auvsim_fossen_law(law, block, n);
  if (status == AUVSIM_FOSSEN_OK) {
    Water water;
    if (v_c_ned) auvsim_fossen_water_of(&water, law, R, nu, v_c_ned, NULL);
    auvsim_fossen_accelerations(nu_dot, law, R, nu, f, v_c_ned ? &water : NULL, NULL);
  }
  free(law);
  return status;
}
