"""Skills of the EV charging mission: locate the port, open the cover, insert, retract."""
