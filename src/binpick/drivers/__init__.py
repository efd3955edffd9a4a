"""Real robots as :class:`~binpick.cell.Cell` objects: the same episode and learning loops that drive
the simulator drive an arm.  :mod:`~binpick.drivers.franka` (a Franka arm over ``franky``)."""
