"""A second simulator written by others (PyBullet) as an evaluation cell: :mod:`~binpick.bullet.cell`,
its gripper :mod:`~binpick.bullet.hand`.  Needs the optional ``pybullet`` package."""
