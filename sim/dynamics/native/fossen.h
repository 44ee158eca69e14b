// Fossen's matrix model (the `fossen` force-law family) in C: its types and functions, with
// no MuJoCo in them.
//
// A term-by-term mirror of the readable Python form, sim/dynamics/fossen.py with the slender
// hull's terms (sim/dynamics/fossen_hull.py) and the fins and propellers
// (sim/dynamics/fossen_actuators.py): the names are the Python names, so the two can be read
// side by side, and the arithmetic follows Python's order. Frames: body FRD about the body
// origin, earth NED, SI units, as in the Python.
//
//   M_RB nu_dot + M_A nu_r_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau
//
// The model comes as one flat block of doubles (its layout below, packed by
// sim/world/fossen_native.py::pack from a FossenModel and its FossenTerms): the same numbers
// as the Python dataclasses, in their field order, so that a MuJoCo plugin can carry it as one
// custom numeric and ctypes can hand it over as one array. `auvsim_fossen_law` turns it, once,
// into a `FossenLaw`: M_RB, T, M = M_RB + M_A and M's Cholesky factor, the symmetric parts the
// Coriolis terms need, the hull terms' and actuators' parameters. The per-call functions then
// only read the law. Nothing here holds mutable global state.

#ifndef AUVSIM_FOSSEN_H_
#define AUVSIM_FOSSEN_H_

#include <stddef.h>

#include "law.h"  // Real, Water

// The entry points ctypes calls (sim/world/fossen_native.py): the library is built with
// hidden visibility, so these are the only symbols of this file it exports.
#if defined(__GNUC__) || defined(__clang__)
#define AUVSIM_FOSSEN_EXPORT __attribute__((visibility("default")))
#else
#define AUVSIM_FOSSEN_EXPORT
#endif

// --- the model block: sim/world/fossen_native.py::pack --------------------------------------
// Offsets (in doubles) of sim/dynamics/fossen.py::FossenModel's fields, then the switches of
// FossenTerms, then the counts and parameters of the hull terms, the formulation and the
// actuators; matrices row-major. The fixed part ends with switches (each 0 or 1); then come
// the K_T thrusters, the F fins, the P propellers and the S cross-flow stations.
enum {
  AUVSIM_FOSSEN_K = 0,                                      // K_T, the number of thrusters
  AUVSIM_FOSSEN_MASS = 1,                                   // mass_kg
  AUVSIM_FOSSEN_INERTIA = 2,                                // inertia_kg_m2 (3 x 3), about G
  AUVSIM_FOSSEN_R_G = AUVSIM_FOSSEN_INERTIA + 9,            // r_G_m (3)
  AUVSIM_FOSSEN_R_B = AUVSIM_FOSSEN_R_G + 3,                // r_B_m (3)
  AUVSIM_FOSSEN_WEIGHT = AUVSIM_FOSSEN_R_B + 3,             // weight_N
  AUVSIM_FOSSEN_BUOYANCY = AUVSIM_FOSSEN_WEIGHT + 1,        // buoyancy_N
  AUVSIM_FOSSEN_M_A = AUVSIM_FOSSEN_BUOYANCY + 1,           // M_A (6 x 6)
  AUVSIM_FOSSEN_D_LINEAR = AUVSIM_FOSSEN_M_A + 36,          // D_linear (6 x 6)
  AUVSIM_FOSSEN_D_QUADRATIC = AUVSIM_FOSSEN_D_LINEAR + 36,  // D_quadratic (6 x 6)
  // FossenTerms, each 0 or 1: coriolis, added_mass_coriolis, damping, restoring, thrust.
  AUVSIM_FOSSEN_TERMS = AUVSIM_FOSSEN_D_QUADRATIC + 36,
  AUVSIM_FOSSEN_NTERMS = 5,
  // F, P and S: the fins, the propellers and the cross-flow stations (whole numbers >= 0).
  AUVSIM_FOSSEN_FINS = AUVSIM_FOSSEN_TERMS + AUVSIM_FOSSEN_NTERMS,
  AUVSIM_FOSSEN_PROPELLERS = AUVSIM_FOSSEN_FINS + 1,
  AUVSIM_FOSSEN_STATIONS = AUVSIM_FOSSEN_PROPELLERS + 1,
  AUVSIM_FOSSEN_RHO = AUVSIM_FOSSEN_STATIONS + 1,           // rho (kg/m^3), the actuators'
  // fossen_hull.py::LiftDrag: span_m, area_m2, CD_0, oswald, rho (0s where off).
  AUVSIM_FOSSEN_LIFT_DRAG = AUVSIM_FOSSEN_RHO + 1,
  // fossen_hull.py::CrossFlow: draft_m, Cd_2D, strip_m, rho (its stations at the end).
  AUVSIM_FOSSEN_CROSS_FLOW = AUVSIM_FOSSEN_LIFT_DRAG + 5,
  // fossen_hull.py::LowSpeedDamping: diagonal (6), fade_rate_s_per_m.
  AUVSIM_FOSSEN_LOW_SPEED = AUVSIM_FOSSEN_CROSS_FLOW + 4,
  // The switches, each 0 or 1, from here to the end of the fixed part:
  // LowSpeedDamping.faded (6);
  AUVSIM_FOSSEN_FADED = AUVSIM_FOSSEN_LOW_SPEED + 7,
  // Formulation.zeroed_added_mass_coriolis as a mask of C_A's 36 entries (1: zeroed);
  AUVSIM_FOSSEN_ZEROED = AUVSIM_FOSSEN_FADED + 6,
  // which hull terms are on: lift_drag, cross_flow, low_speed_damping;
  AUVSIM_FOSSEN_HULL = AUVSIM_FOSSEN_ZEROED + 36,
  // Formulation: rigid_body_velocity "relative" (1) or "absolute" (0), current_frame
  // "heading" (1) or "body" (0).
  AUVSIM_FOSSEN_FORMULATION = AUVSIM_FOSSEN_HULL + 3,
  // The thrusters: thruster_positions_m (K_T x 3), then thruster_axes (K_T x 3).
  AUVSIM_FOSSEN_THRUSTERS = AUVSIM_FOSSEN_FORMULATION + 2,
  // Then each fin (FIN_SIZE doubles: position_m (3), axis (3), area_m2, lift_slope,
  // drag_slope, limit_rad), then each propeller (PROPELLER_SIZE: position_m (3), axis (3),
  // diameter_m, KT_0, KT_J, KQ_0, KQ_J, wake_fraction, thrust_deduction, torque_share,
  // advance over the ground (1) or through the water (0), speed_min, speed_max (rev/s)),
  // then the S stations_m of the cross flow.
  AUVSIM_FOSSEN_FIN_SIZE = 10,
  AUVSIM_FOSSEN_PROPELLER_SIZE = 17,
};

// The most fins, propellers and cross-flow stations a FossenLaw holds (its arrays are fixed).
#define AUVSIM_FOSSEN_MAX_FINS 16
#define AUVSIM_FOSSEN_MAX_PROPELLERS 8
#define AUVSIM_FOSSEN_MAX_STATIONS 256

// What `auvsim_fossen_law` says of a block (sim/world/fossen_native.py words each).
enum {
  AUVSIM_FOSSEN_OK = 0,
  AUVSIM_FOSSEN_BAD_SIZE = 1,           // a count not a whole number >= 0, or n != its size
  AUVSIM_FOSSEN_NOT_FINITE = 2,         // a value is NaN or infinite
  AUVSIM_FOSSEN_BAD_SWITCH = 3,         // a switch is neither 0 nor 1
  AUVSIM_FOSSEN_NOT_SYMMETRIC = 4,      // M = M_RB + M_A is not exactly symmetric
  AUVSIM_FOSSEN_NOT_POSITIVE_DEFINITE = 5,  // its Cholesky factorisation fails
  AUVSIM_FOSSEN_NO_MEMORY = 6,          // auvsim_fossen_block_accelerations's malloc failed
  AUVSIM_FOSSEN_TOO_MANY = 7,           // more fins, propellers or stations than the MAX_s
};

// sim/dynamics/fossen.py::FossenTerms, each 0 or 1.
typedef struct {
  int coriolis, added_mass_coriolis, damping, restoring, thrust;
} FossenTerms;

// sim/dynamics/fossen_actuators.py::Fin, with its lift's direction a x e_x.
typedef struct {
  Real position_m[3], axis[3], area_m2, lift_slope, drag_slope, limit_rad;
  Real lift_dir[3];
} FossenFin;

// sim/dynamics/fossen_actuators.py::Propeller; `ground`: advance_speed "ground" (else
// "water"); speed_min, speed_max its speed_limits_rps.
typedef struct {
  Real position_m[3], axis[3], diameter_m, KT_0, KT_J, KQ_0, KQ_J, wake_fraction,
      thrust_deduction, torque_share, speed_min, speed_max;
  int ground;
} FossenPropeller;

// sim/dynamics/fossen_hull.py's terms; `on` 0 where the vehicle file has none.
typedef struct {
  int on;
  Real span_m, area_m2, CD_0, oswald, rho;
  Real aspect_ratio, lift_slope;  // LiftDrag's properties, derived once
} FossenLiftDrag;

typedef struct {
  int on, S;
  Real draft_m, Cd_2D, strip_m, rho;
  Real stations_m[AUVSIM_FOSSEN_MAX_STATIONS];
} FossenCrossFlow;

typedef struct {
  int on;
  Real diagonal[6];
  int faded[6];
  Real fade_rate_s_per_m;
} FossenLowSpeedDamping;

// sim/dynamics/fossen.py::FossenModel with the matrices its equation needs at every call,
// derived once by `auvsim_fossen_law` (the Python keeps M_RB, M^-1 and T on the model).
typedef struct {
  int K;                 // K_T, the thrusters
  int F, P;              // the fins and the propellers: K_T + F + P actuators
  FossenTerms terms;
  int relative;          // Formulation.rigid_body_velocity == "relative"
  int heading;           // Formulation.current_frame == "heading"
  int zeroed_any;        // whether any entry of C_A is zeroed
  int zeroed[36];        // Formulation.zeroed_added_mass_coriolis as a mask
  Real mass_kg, inertia_kg_m2[9], r_G_m[3], r_B_m[3], weight_N, buoyancy_N;
  Real rho;
  Real M_RB[36];         // rigid_body_mass_matrix
  Real M_A[36];          // as given, for the water's rate M_A nu_c_dot
  Real M_RB_sym[36];     // sym(M_RB) and sym(M_A): coriolis_term's _momenta
  Real M_A_sym[36];
  Real D_linear[36], D_quadratic[36];
  Real M[36];            // mass_matrix, M_RB + M_A
  Real M_cholesky[36];   // L with M = L L^T, lower triangle (the upper is 0)
  FossenLiftDrag lift_drag;
  FossenCrossFlow cross_flow;
  FossenLowSpeedDamping low_speed_damping;
  FossenFin fins[AUVSIM_FOSSEN_MAX_FINS];
  FossenPropeller propellers[AUVSIM_FOSSEN_MAX_PROPELLERS];
  Real T[];              // thrust_configuration (6 x K_T), row-major: T[K i + k]
} FossenLaw;

// The number of doubles of a block with K thrusters (no fins, propellers or stations), of one
// with K_T thrusters, F fins, P propellers and S stations, and the bytes of a FossenLaw.
AUVSIM_FOSSEN_EXPORT int auvsim_fossen_block_size(int K);
AUVSIM_FOSSEN_EXPORT int auvsim_fossen_block_size_of(int K, int F, int P, int S);
AUVSIM_FOSSEN_EXPORT size_t auvsim_fossen_law_size(int K);
// The counts [K_T, F, P, S] of a block of n doubles: AUVSIM_FOSSEN_OK, BAD_SIZE (a count not
// a whole number >= 0, or n not their block's size) or TOO_MANY.
AUVSIM_FOSSEN_EXPORT int auvsim_fossen_block_counts(int counts[4], const Real* block, int n);
// The law of a block of n doubles, into `law` (auvsim_fossen_law_size(K) bytes, K =
// block[AUVSIM_FOSSEN_K]): AUVSIM_FOSSEN_OK, or what is wrong with the block.
AUVSIM_FOSSEN_EXPORT int auvsim_fossen_law(FossenLaw* law, const Real* block, int n);
// The matrices the law derived (T: 6 K doubles), for the equivalence tests.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_matrices(const FossenLaw* law, Real M_RB[36],
                                                 Real M[36], Real M_cholesky[36], Real* T);

// --- the terms: sim/dynamics/fossen.py and its hull and actuators, one function each -------
// coriolis_term: C(nu) nu of a 6 x 6 M (its symmetric part), Fossen (2021), Theorem 3.2.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_coriolis_term(Real out[6], const Real M[36],
                                                      const Real nu[6]);
// _added_mass_coriolis: C_A(nu_r) nu_r with the formulation's zeroed entries of C_A.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_added_mass_coriolis(Real out[6], const FossenLaw* law,
                                                            const Real nu_r[6]);
// damping_force: -(D_linear nu_r + D_quadratic (|nu_r| o nu_r)).
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_damping_force(Real out[6], const FossenLaw* law,
                                                      const Real nu_r[6]);
// fossen_hull.py: lift_drag_force, cross_flow_force, low_speed_damping_force (each of the
// law's parameters, whether on or not) and hull_force (the sum of those that are on).
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_lift_drag_force(Real out[6], const FossenLaw* law,
                                                        const Real nu_r[6]);
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_cross_flow_force(Real out[6], const FossenLaw* law,
                                                         const Real nu_r[6]);
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_low_speed_damping_force(Real out[6],
                                                                const FossenLaw* law,
                                                                const Real nu_r[6]);
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_hull_force(Real out[6], const FossenLaw* law,
                                                   const Real nu_r[6]);
// restoring_force: g(eta) from the body-to-NED rotation R (row-major).
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_restoring_force(Real out[6], const FossenLaw* law,
                                                        const Real R[9]);
// thrust_force: T f for K_T thrusts f (N).
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_thrust_force(Real out[6], const FossenLaw* law,
                                                     const Real* f);
// fossen_actuators.py: fin_force for F deflections (rad), propeller_force for P speeds
// (rev/s), each clamped to its limits; actuator_force for all K_T + F + P states f.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_fin_force(Real out[6], const FossenLaw* law,
                                                  const Real* delta, const Real nu_r[6]);
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_propeller_force(Real out[6], const FossenLaw* law,
                                                        const Real* n, const Real nu[6],
                                                        const Real nu_r[6]);
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_actuator_force(Real out[6], const FossenLaw* law,
                                                       const Real* f, const Real nu[6],
                                                       const Real nu_r[6]);
// The actuators' states within a step (sim/world/fossen_physics.py::servo_positions_mixed):
// from `start` (K_T + F + P) under the held `command`, with each one's decay factor
// exp(-(t - t0) / tau) (used where tau > 0): a thruster's the exact lag of its command, a
// fin's or propeller's the clamped exact servo response (fossen_actuators.py::
// servo_positions), clamped to the law's limits. `servo_positions_mixed` is the same with
// the factors evaluated from `elapsed_s`, as the Python function of that name.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_actuator_states(Real* out, const FossenLaw* law,
                                                        const Real* start,
                                                        const Real* command,
                                                        const Real* tau, const Real* decay);
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_servo_positions_mixed(Real* out, const FossenLaw* law,
                                                              const Real* start,
                                                              const Real* command,
                                                              const Real* tau, Real elapsed_s);
// constant_current: the water (body frame) of a constant NED current v_c_ned.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_constant_current(Water* out, const Real R[9],
                                                         const Real nu[6],
                                                         const Real v_c_ned[3]);
// heading_current: the current turned by the heading alone, with its rate (NULL: constant).
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_heading_current(Water* out, const Real R[9],
                                                        const Real nu[6],
                                                        const Real v_c_ned[3],
                                                        const Real* v_c_rate_ned);
// water_of: the water of a current v_c_ned changing at v_c_rate_ned (NULL: constant) in the
// law's current frame.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_water_of(Water* out, const FossenLaw* law,
                                                 const Real R[9], const Real nu[6],
                                                 const Real v_c_ned[3],
                                                 const Real* v_c_rate_ned);
// generalized_force: F with M nu_dot = F. f (the K_T + F + P actuators' states), water and
// wrench (body frame, N and N m about the origin) may each be NULL: no actuators, still
// water, no wrench.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_generalized_force(Real F[6], const FossenLaw* law,
                                                          const Real R[9], const Real nu[6],
                                                          const Real* f, const Water* water,
                                                          const Real* wrench);
// accelerations: nu_dot = M^-1 F by M's Cholesky factor; the arguments of generalized_force.
AUVSIM_FOSSEN_EXPORT void auvsim_fossen_accelerations(Real nu_dot[6], const FossenLaw* law,
                                                      const Real R[9], const Real nu[6],
                                                      const Real* f, const Water* water,
                                                      const Real* wrench);
// accelerations straight from a block of n doubles in a constant NED current v_c_ned (NULL:
// still water; in the law's current frame), the law built for this one call: what
// `auvsim_fossen_law` returns.
AUVSIM_FOSSEN_EXPORT int auvsim_fossen_block_accelerations(Real nu_dot[6], const Real* block,
                                                           int n, const Real R[9],
                                                           const Real nu[6], const Real* f,
                                                           const Real* v_c_ned);

#endif  // AUVSIM_FOSSEN_H_
