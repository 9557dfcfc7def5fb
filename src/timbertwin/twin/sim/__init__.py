"""What of the twin needs the simulated cell (it may import :mod:`timbertwin.robot.sim`).

* :mod:`.profiles`: the disturbance profiles of a campaign (``paper``, ``stress``,
  ``none``);
* :mod:`.joint_cell`: the cell of one cross-lap joint with those disturbances applied
  to the physics only, and the ground truth read from it;
* :mod:`.operator` and :mod:`.teach`: the simulated human who teaches in free drive
  (eq. 1), and the ``teach`` service;
* :mod:`.assembly`: the simulated assembly cell, the simulated human of collaboration
  mode, and the services only a simulation offers.

Everything outside this package works with any :class:`~timbertwin.robot.Robot`.
"""
