"""Data of the learning loop: the crash-safe attempt store and the training windows.

NumPy and the standard library only (sqlite3): collectors and robots write attempts without torch.
"""
