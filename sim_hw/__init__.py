"""sim_hw: pybullet worlds that behave like the hardware of both sites.

Knows nothing of the network: services wrap these classes unchanged.
"""
