"""Time-only scenario pieces: reference, output envelope, disturbance.

Each piece evaluates at a scalar time or an array of times ``t`` and returns
arrays of shape ``t.shape + (2,)`` (pitch, yaw).
"""
