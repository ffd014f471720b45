"""Skills of the peg-in-hole missions (after Yang, Nemec, Ude, Krüger, Savarimuthu et al. 2014):
find the part with the depth camera (``locate_part``), replay a demonstration as Cartesian DMPs
with force feedback, phase stopping and learning over runs (``dmp_insert``); the demonstration
file format, the recorders (scripted demonstrator in simulation, freedrive on a real arm), the
learning store and the ``chargehand demo`` command. See docs/peg_in_hole.md.
"""
