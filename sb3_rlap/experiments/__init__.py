"""The experiment side: the benchmark harness (``benchmark``), the rl-zoo3 command line (``cli``, ``zoo``,
``train``, ``enjoy``) and hyperparameter loading. Needs ``pip install "sb3_rlap[experiments]"``."""
