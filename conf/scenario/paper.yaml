# @package _global_
# The paper's scenario of Section 4 as the other groups set it by default:
# reference, envelope and disturbance `paper`, T = 40 s. Nothing to change.
