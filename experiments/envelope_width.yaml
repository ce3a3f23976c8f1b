# Width of the constraint tube around the reference, x_d - w < x1 < x_d + 1 [rad]:
# how close the barrier lets pitch and yaw come to the lower bound. x1(0) = (0.5, 0.8)
# and x_d(0) = (0, 1.4) put x1(0) 0.6 rad below x_d on yaw, so w must exceed 0.6.
description: Lower width w of a tube envelope (x_d - w < x1 < x_d + 1), Case 1 controller
estimate: about 15 s on 2 cores
overrides:
  - case=1
  - envelope=tube
  - envelope.lower_width=[0.7,0.7],[1.0,1.0],[1.5,1.5]
tables:
  - name: envelope_width
    columns: [envelope.lower_width, status, rmse_z1_*, time_outside_*, min_margin_lower_*, max_abs_xi_*, max_abs_u0_*]
    formats: [csv, md, latex]
post: [print_table]
