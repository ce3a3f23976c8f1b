# Case 1 controller: TVBLF virtual control (26)-(27), RBF network, Dhat
# saturation compensation, control (33), adaptive laws (34)-(35).
# The gains are the schema's defaults (heli_cli/config/schema.py: ControllerConfig).
defaults:
  - base_controller
  - nominal: same
  - _self_
