# The paper's reproduction: Cases 1-3 of Section 4 at its settings, T = 40 s, then
# figures in the layout of Figures 2-4 and claims.md (each claim of Section 4 with
# its verdict and measured evidence), all computed from the runs.
#   heli experiment paper                        # about 80 s with the numpy integrator
#   heli experiment paper sim.T=12               # a quick look (the claims then cover 12 s only)
description: Cases 1-3 of Section 4 with the paper's settings; Figures 2-4, comparison table, claims.md
estimate: about 80 s (the numpy integrator)
overrides:
  - case=1,2,3
tables:
  - name: cases
    columns: [case, status, rmse_z1_1, rmse_z1_2, max_abs_z1_late_1, max_abs_z1_late_2,
              time_outside_1, time_outside_2, violations_1, violations_2,
              min_margin_lower_1, min_margin_lower_2, min_margin_upper_1, min_margin_upper_2,
              max_abs_u0_1, max_abs_u0_2, max_abs_u_1, max_abs_u_2,
              saturated_fraction_1, saturated_fraction_2]
    formats: [csv, md, latex]
    precision: 4
post: [print_table, paper]
