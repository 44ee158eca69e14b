"""The scenario's schema, one module per section (`[vehicle]`, `[current]`, `[[faults]]`, ...):
each holds its section's model and, where a check spans the scenario, that section's own
`check(sc, path, tank)`. `sim/run/scenario.py` composes them into the `Scenario` and runs the
checks; `base` holds what they share."""
