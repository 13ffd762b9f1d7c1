"""Session-wide isolation for tests that talk over real DDS.

Every pytest session runs on its own ROS_DOMAIN_ID (unless one is given) and keeps
discovery on this host, so concurrent runs on one machine never see each other.
Subprocesses started by tests inherit these variables.
"""

import os
import random

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if "ROS_DOMAIN_ID" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(random.Random(os.getpid()).randint(10, 99))
