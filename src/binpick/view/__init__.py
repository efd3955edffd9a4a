"""Pictures of what the planner saw and chose: 2D images (:mod:`~binpick.view.draw`, PNG) and the 3D
view of a plan (:mod:`~binpick.view.scene3d`, rerun; extra ``view``)."""
