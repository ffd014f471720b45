"""Backend factories (entry-point group ``chargehand.backends``) adapting ``hardware`` robots
to the executive's backend protocol (:mod:`executive.backend`)."""
