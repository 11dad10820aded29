"""The one registry of algorithms, read by rl-zoo3's registration, the benchmark and its report; and the
variant it was demonstrated with, RLAP-SOP on TD3 (its folder plus one registry entry)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3

import sb3_rlap
from sb3_rlap import RLAP_SOP_TD3
from sb3_rlap.experiments.benchmark.cli import build_parser
from sb3_rlap.experiments.benchmark.settings import ALGO_LABELS, ALGO_ORDER, REFERENCE_OF, accepted_keys
from sb3_rlap.experiments.registry import REGISTRY, algorithms, benchmark_algorithms, zoo_algorithms
from sb3_rlap.rlap import RLAP, SingleObjectivePlanning
from tests.conftest import CARTPOLE, tiny_kwargs


def test_every_entry_is_complete_and_consistent() -> None:
    assert len({entry.label for entry in REGISTRY.values()}) == len(REGISTRY)
    assert len({entry.color for entry in REGISTRY.values()}) == len(REGISTRY)
    for name, entry in REGISTRY.items():
        assert entry.name == name and os.path.isfile(entry.hyperparams_file)
        # Each algorithm is compared with RLAP-MOP on its own base, which is compared with nothing.
        if entry.reference is None:
            assert name.startswith("rlap_mop")
        else:
            reference = REGISTRY[entry.reference]
            assert reference.reference is None and issubclass(reference.cls, RLAP)
        # Registered with rl-zoo3 exactly when it is this package's (SB3's TD3 and SAC are rl-zoo3's already).
        assert (entry.sampler is not None) == entry.cls.__module__.startswith("sb3_rlap")


def test_the_benchmark_the_report_and_rl_zoo3_read_the_registry() -> None:
    assert tuple(REGISTRY) == ALGO_ORDER and set(benchmark_algorithms()) == set(REGISTRY)
    assert {name: entry.label for name, entry in REGISTRY.items()} == ALGO_LABELS
    assert {name: e.reference for name, e in REGISTRY.items() if e.reference} == REFERENCE_OF
    assert algorithms() == {name: entry.cls for name, entry in zoo_algorithms().items()}
    choices = next(action for action in build_parser()._actions if action.dest == "algos").choices
    assert list(choices) == list(REGISTRY)


def test_rlap_sop_on_td3_is_one_entry() -> None:
    entry = REGISTRY["rlap_sop_td3"]
    assert entry.cls is RLAP_SOP_TD3 and entry.reference == "rlap_mop_td3" and entry.label == "RLAP-SOP (TD3)"
    assert issubclass(RLAP_SOP_TD3, SingleObjectivePlanning) and issubclass(RLAP_SOP_TD3, TD3)
    assert {"planner_kwargs", "planner", "policy_delay"} <= accepted_keys("rlap_sop_td3")
    assert "planner_kwargs" not in accepted_keys("td3")


def test_rlap_sop_on_td3_learns_plans_and_round_trips(tmp_path) -> None:
    model = RLAP_SOP_TD3("MlpPolicy", CARTPOLE, **tiny_kwargs(planner="torch"))
    model.learn(300)
    assert model.total_planned_steps > 0 and len(model.planned_pairs) > 0
    assert model.logger.name_to_value.get("rlap/msd_loss", 0.0) > 0  # the imitation term took part
    assert len(model.critic.q_networks) == 2 and model.policy_delay == 2  # TD3's twin critics and delay
    model.save(tmp_path / "model.zip")
    loaded = RLAP_SOP_TD3.load(tmp_path / "model.zip", device="cpu")
    obs = np.array([[0.1, 0.0, 0.05, 0.0]], dtype=np.float32)
    assert type(loaded) is RLAP_SOP_TD3 and loaded.current_msd_coef == model.current_msd_coef
    assert np.array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    assert all(th.equal(a, b) for a, b in zip(loaded.policy.parameters(), model.policy.parameters(), strict=True))


def test_the_variant_is_in_the_command_lines(capsys: pytest.CaptureFixture) -> None:
    from sb3_rlap.experiments.cli import main

    assert main(["--help"]) == 0
    assert "rlap_sop_td3" in capsys.readouterr().out  # sb3-rlap's help lists the registry's rl-zoo3 algorithms
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--help"])
    assert "rlap_sop_td3" in capsys.readouterr().out  # and the benchmark's --algos


TOY_VARIANT = '''
from sb3_rlap.rlap_mop import MlpPolicy, RLAP_MOP


class RLAP_MOP_TOY(RLAP_MOP):
    """RLAP-MOP under another name: a throwaway variant."""


__all__ = ["RLAP_MOP_TOY", "MlpPolicy"]
'''
TOY_ENTRY = (
    '        Variant("rlap_mop_toy", "sb3_rlap.rlap_mop_toy:RLAP_MOP_TOY", "toy", "tab:gray", "rlap_mop",'
    ' "sample_rlap_mop_params"),\n'
)
TOY_CHECKS = """
import os, runpy, sys
import rl_zoo3, rl_zoo3.hyperparams_opt
import sb3_rlap
from sb3_rlap import RLAP_MOP_TOY
from sb3_rlap.experiments.benchmark.cli import build_parser
from sb3_rlap.experiments.benchmark.settings import ALGO_LABELS, REFERENCE_OF, resolve_hyperparams
from sb3_rlap.experiments.zoo import register_with_rl_zoo3

assert sb3_rlap.__file__.startswith(os.getcwd()), sb3_rlap.__file__  # the copy, not the installed package
assert "RLAP_MOP_TOY" in sb3_rlap.__all__
register_with_rl_zoo3()
assert rl_zoo3.ALGOS["rlap_mop_toy"] is RLAP_MOP_TOY and "rlap_mop_toy" in rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER
choices = next(action for action in build_parser()._actions if action.dest == "algos").choices
assert "rlap_mop_toy" in choices and ALGO_LABELS["rlap_mop_toy"] == "toy" and REFERENCE_OF["rlap_mop_toy"] == "rlap_mop"
assert ".. autoclass:: sb3_rlap.RLAP_MOP_TOY" in runpy.run_path(sys.argv[1])["algorithm_directives"]()
small = dict(population_size=8, n_generations=2)
model = RLAP_MOP_TOY("MlpPolicy", "sb3_rlap/MOCartPole-v0", learning_starts=20, planner_kwargs=small)
model.learn(60)
print("the toy variant is known everywhere")
"""


def test_a_new_variant_is_its_folder_its_yaml_and_one_entry(tmp_path) -> None:
    """A copy of the package with a throwaway variant added as the registry's docstring says: the exports,
    rl-zoo3, the benchmark's names and labels and the API page know it, with no other file edited."""
    package = tmp_path / "sb3_rlap"
    shutil.copytree(os.path.dirname(sb3_rlap.__file__), package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "rlap_mop_toy").mkdir()
    (package / "rlap_mop_toy" / "__init__.py").write_text(TOY_VARIANT)
    shutil.copy(package / "hyperparams" / "rlap_mop.yml", package / "hyperparams" / "rlap_mop_toy.yml")
    registry = (package / "registry.py").read_text()
    end = registry.index("    )\n}\n", registry.index("VARIANTS: dict[str, Variant]"))
    (package / "registry.py").write_text(registry[:end] + TOY_ENTRY + registry[end:])
    conf = os.path.join(os.path.dirname(os.path.dirname(__file__)), "docs", "conf.py")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    result = subprocess.run(
        [sys.executable, "-c", TOY_CHECKS, conf], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert "the toy variant is known everywhere" in result.stdout
