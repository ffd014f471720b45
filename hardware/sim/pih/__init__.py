"""The peg-in-hole layout of the simulated cell: a table with a Cranfield faceplate, a peg held
on the flange with a grasp error, the wrist F/T sensor, and a fixed depth camera over the table.
See ``docs/peg_in_hole.md``. Import :mod:`hardware.sim.pih.cell` for :class:`PegInHoleCell`
(this package's ``__init__`` imports nothing, so :mod:`hardware.sim.config` can use its settings).
"""
