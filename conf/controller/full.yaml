# Case 1 controller: TVBLF virtual control (26)-(27), RBF network, Dhat
# saturation compensation, control (33), adaptive laws (34)-(35).
defaults:
  - base_controller
  - nominal: same
  - _self_
variant: full
c1: [10.0, 15.0]     # c_11, c_12 [1/s]
c2: [15.0, 15.0]     # diag(c_2) [1/s]
gamma: [0.1, 0.1]    # gamma_i of (27)
Gamma1: 64.0         # Gamma_1 = 64 I
eta1: 0.1            # printed sigma_1
Gamma2: 1.0
eta2: 0.05           # printed sigma_2
d0: 0.5
rbf:
  nodes: 64
  width: 1.5
  seed: 0
