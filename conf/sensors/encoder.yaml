# The Quanser rig's sensors (heli_cli/model/sensors.py, docs/rig.md): quadrature
# encoders read at the controller's sample instants (needs controller.sample_time > 0),
# rates from a second-order filtered derivative of the quantised angle. Counts, noise
# and rate filter: heli_cli/config/schema.py: SensorsConfig (from setup_lab_heli_2d.m).
defaults:
  - base_sensors
  - _self_
kind: encoder
