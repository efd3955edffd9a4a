"""The self-supervised learning loop (paper Sec. III-E, IV-A): schedule, training windows, training, the loop.

Needs torch (extra ``train``) for training; the schedule and the windows are NumPy only.
"""
