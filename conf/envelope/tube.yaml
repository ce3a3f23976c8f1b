# A tube around the reference: x_d - lower_width < x1 < x_d + upper_width [rad];
# set final_*_width and tau [s] for a width shrinking exponentially.
defaults:
  - base_tube
  - _self_
lower_width: [1.0, 1.0]
upper_width: [1.0, 1.0]
final_lower_width: null
final_upper_width: null
tau: .inf
