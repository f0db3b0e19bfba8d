"""The uncertain world between the simulator and the controller (issue 37).

`settings`: what is uncertain (sensing, estimation, actuation, a failed satellite, the
target's model) as frozen settings, and the registered presets (`none`, `realistic`, one per
source). `noise`: each episode's random streams, seeded from its seed, drawn in portable
arithmetic. `sensing` and `estimators`: what the controller reads. `actuation`: what the
thrusters deliver. `stages.World` joins them for a control step; under `none` no stage
exists and the episode is the perfect world's, bit for bit.
"""
