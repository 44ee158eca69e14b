// The plugin's input block in mjData.userdata, relative to the instance's `userdata`
// attribute. Generated from sim/world/plugin.py::USERDATA_SLOTS by
// `python -m sim.world.plugin`: do not edit (a test holds it to the Python table).

#ifndef AUVSIM_USERDATA_H_
#define AUVSIM_USERDATA_H_

// wrench: body-frame wrench [X, Y, Z, K, M, N] (FRD, N and N m, about the body origin), added
// to F before M^-1, so it sees the added mass.
#define AUVSIM_USERDATA_WRENCH 0
#define AUVSIM_USERDATA_WRENCH_SIZE 6

// thrust_factor: a factor on each thruster's (X_Ti, M_Ti, N_Ti), 1 after every reset (the
// plugin's reset writes it; mj_resetData zeroes userdata before).
#define AUVSIM_USERDATA_THRUST_FACTOR 6
#define AUVSIM_USERDATA_THRUST_FACTOR_SIZE 4

// current: the current's per-sample inputs (sim/dynamics/current.py::sample_inputs): its base
// velocity b at the control sample's start (3, NED, m/s), b's rate over the sample (3, m/s^2)
// and the sample's start time (s); the plugin evaluates c = f(z) b(t) with b(t) = b0 + rate (t
// - t0) at every RK4 stage's time and depth, f from the numerics `auvsim.current.*`; six zeros
// (the reset value) is still water.
#define AUVSIM_USERDATA_CURRENT 10
#define AUVSIM_USERDATA_CURRENT_SIZE 7

#define AUVSIM_USERDATA_SIZE 17

#endif  // AUVSIM_USERDATA_H_
