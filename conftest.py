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

# The repo-root package directories (<pkg>/, holding <pkg>/<pkg>/) have no __init__.py: with the
# cwd on sys.path (`python -m pytest`) and --import-mode=importlib, `import <pkg>` could bind an
# empty namespace package. Put each package's source root first and import it once, so every
# test module sees the real packages.
import importlib
import pathlib
import sys

_ROOT = pathlib.Path(__file__).resolve().parent
for _pkg in ("sst_msgs_py", "sst_kinematics", "sst_stiffness", "sst_bringup"):
    if str(_ROOT / _pkg) not in sys.path:
        sys.path.insert(0, str(_ROOT / _pkg))
    importlib.import_module(_pkg)

