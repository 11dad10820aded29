"""Print pip constraints that pin each package whose floor CI tests to the floor setup.cfg declares.

torch is left out: only the 2.13 build installs on the CI machine (``torch>=2.3`` is SB3 2.7's own floor).
"""

from __future__ import annotations

import configparser
import re
from pathlib import Path

TESTED = ("stable-baselines3", "gymnasium", "mo-gymnasium", "pymoo", "scipy", "numpy", "rl-zoo3")

config = configparser.ConfigParser()
config.read(Path(__file__).resolve().parent.parent / "setup.cfg")
requirements = config["options"]["install_requires"] + config["options.extras_require"]["experiments"]
for line in requirements.splitlines():
    floor = re.match(r"\s*([A-Za-z0-9_.-]+)\s*>=\s*([0-9][^,\s]*)", line)
    if floor and floor.group(1).lower() in TESTED:
        print(f"{floor.group(1)}=={floor.group(2)}")
