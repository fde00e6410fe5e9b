"""formation: e-puck leader-follower formation learned with epsilon-greedy GQ(lambda).

Start at README.md; docs/architecture.md maps every folder.
"""

__version__ = "0.1.0"
