"""The fidelity benchmark: the force the hand feels against the full-mesh truth, end to end.

A case runs the real system (the host simulator, the virtual CAN bus and a device) on a scripted hand
trajectory, then computes the truth at every recorded board tick: the whole mesh's quasi-static solution with the
same technique from the same tool point, converged (host/contact's ``hapticsim-contact-reference``), and compares.
"""
