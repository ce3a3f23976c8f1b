"""Identification of the plant (1)-(7) from a measured record (``heli identify``).

``record`` reads and checks a record, ``regressors`` gives the equation-error
start (linear least squares on filtered derivatives), ``fit`` refines it by
output error (windowed simulation under the recorded voltages), ``experiment``
simulates a closed-loop identification experiment (test data, scripts/), and
``report`` writes an identification's folder.
"""
