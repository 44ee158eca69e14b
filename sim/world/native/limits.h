// The range [lo, hi] of every coefficient the plugin reads, as the vehicle file's
// schema has it. Generated from sim/dynamics/params.py::limit_of by
// `python -m sim.world.plugin`: do not edit (a test holds it to the Python table).

#ifndef AUVSIM_LIMITS_H_
#define AUVSIM_LIMITS_H_

// X("auvsim.<section>.<key>", lo, hi) for each scalar coefficient.
#define AUVSIM_LIMITS(X) \
  X("auvsim.constants.rho", 1.0, 20000.0) \
  X("auvsim.constants.g", 0.01, 100.0) \
  X("auvsim.constants.l", 0.01, 1000.0) \
  X("auvsim.rigid_body.m", 0.001, 100000000.0) \
  X("auvsim.rigid_body.I_x", 1e-09, 100000000000000.0) \
  X("auvsim.rigid_body.I_y", 1e-09, 100000000000000.0) \
  X("auvsim.rigid_body.I_z", 1e-09, 100000000000000.0) \
  X("auvsim.rigid_body.I_xy", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.I_yz", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.I_xz", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.x_G", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.y_G", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.z_G", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.x_B", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.y_B", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.z_B", -1000000000.0, 1000000000.0) \
  X("auvsim.rigid_body.B_over_W", 0.01, 100.0) \
  X("auvsim.added_mass.X_udot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.Y_vdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.Y_rdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.Y_pdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.Z_wdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.Z_qdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.K_vdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.K_pdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.K_rdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.M_wdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.M_qdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.N_vdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.N_pdot", -1000000000.0, 1000000000.0) \
  X("auvsim.added_mass.N_rdot", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.X_vv", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.X_ww", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.X_qq", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.X_rr", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Y_v", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Y_vav", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Y_r", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Y_rar", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Z_vv", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Z_w", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Z_waw", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Z_q", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.Z_qaq", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.K_v", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.K_r", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.K_rar", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.K_p", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.M_vv", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.M_w", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.M_waw", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.M_q", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.M_qaq", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.N_v", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.N_vav", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.N_r", -1000000000.0, 1000000000.0) \
  X("auvsim.damping.N_rar", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.u0", 0.001, 100.0) \
  X("auvsim.thrust.n0", 1e-06, 1000.0) \
  X("auvsim.thrust.a_X", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.b_X", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.c_X", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.d_X", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.a_M", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.b_M", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.c_M", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.d_M", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.a_N", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.b_N", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.c_N", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.d_N", -1000000000.0, 1000000000.0) \
  X("auvsim.thrust.n_min", -1000.0, 1000.0) \
  X("auvsim.thrust.n_max", 1e-06, 1000.0) \
  X("auvsim.thrust.u_low", 1e-09, 100.0) \
  X("auvsim.thrust.rotor_tau", 0.0, 1000.0)

#endif  // AUVSIM_LIMITS_H_
