"""
What the tests share: the repository's paths, the documented hyper-parameters, the environment of a
``python -m sb3_trpo_replay`` child, a Monitor file writer, a model-file editor; and SB3's temporary folder.

SB3's ``configure()`` without a folder (every model's default logger) makes a ``SB3-<date>`` folder in the system's
temporary folder: it is pointed at pytest's temporary folder of the session (``$SB3_LOGDIR``, inherited by the
child processes), so that no test leaves a file outside pytest's temporary folders.
"""

from __future__ import annotations

import inspect
import json
import os
import zipfile
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
HYPERPARAMS_FILE = REPO_ROOT / "hyperparams" / "trpo_replay.yml"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Entries of the hyperparameter file for MinAtar image tasks (the `minatar` extra)
MINATAR_ENVS = ["MinAtar/Breakout-v1", "MinAtar/SpaceInvaders-v1"]

#: Constructor arguments of TRPOReplay that the hyperparameter file may use (from the paper's settings)
DOCUMENTED_KWARGS = {
    "learning_rate",
    "n_steps",
    "replay_segments",
    "gamma",
    "gae_lambda",
    "vf_learning_rate",
    "n_vf_updates",
    "vf_batch_size",
    "n_policy_updates",
    "kl_radius",
    "barrier_coef",
    "normalize_advantage",
    "preconditioner",
    "kfac_kwargs",
    "policy_kwargs",
}
#: Set by the command line, never by the hyperparameter file
CLI_ONLY_KWARGS = {"env", "seed", "verbose", "device", "tensorboard_log"}

MUJOCO_ENVS = [
    "Ant-v5",
    "HalfCheetah-v5",
    "Hopper-v5",
    "Humanoid-v5",
    "HumanoidStandup-v5",
    "InvertedPendulum-v5",
    "InvertedDoublePendulum-v5",
    "Pusher-v5",
    "Reacher-v5",
    "Swimmer-v5",
    "Walker2d-v5",
]


def trpo_replay_kwargs() -> set[str]:
    """
    :return: keyword arguments of ``TRPOReplay.__init__`` usable from a hyperparameter file
    """
    from sb3_trpo_replay import TRPOReplay

    parameters = inspect.signature(TRPOReplay.__init__).parameters
    return {name for name in parameters if not name.startswith("_")} - {"self", "policy"} - CLI_ONLY_KWARGS


def subprocess_env() -> dict[str, str]:
    """
    :return: the environment of a ``python -m sb3_trpo_replay`` child (one torch thread, the package found
        even when it is not installed)
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH", "")]))
    env["OMP_NUM_THREADS"] = "1"
    return env


def write_monitor_csv(path: Path, rows: list[tuple[float, int, float]], t_start: float = 1_700_000_000.0) -> None:
    """
    Write a file in the format of ``stable_baselines3.common.monitor.Monitor``.

    :param path: the ``*.monitor.csv`` file
    :param rows: (episode return, episode length, seconds since t_start) for each episode
    :param t_start: wall-clock start time of the monitor
    """
    header = json.dumps({"t_start": t_start, "env_id": "CartPole-v1"})
    lines = [f"#{header}", "r,l,t"] + [f"{r},{length},{t}" for r, length, t in rows]
    path.write_text("\n".join(lines) + "\n")


def edit_model_data(path: Path, edit: Callable[[dict], None]) -> None:
    """
    Rewrite the attributes of a model file saved by SB3's ``save()`` (its ``data`` member, JSON), in place: an older
    file is made by deleting or changing what today's saves.

    :param path: the ``.zip`` file
    :param edit: changes the attributes' dict in place
    """
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    edit(data)
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)


@pytest.fixture(autouse=True, scope="session")
def _library_temporary_folders(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """SB3's default logger folder under pytest's."""
    folders = {"SB3_LOGDIR": tmp_path_factory.getbasetemp() / "sb3"}
    previous = {key: os.environ.get(key) for key in folders}
    for key, folder in folders.items():
        folder.mkdir(parents=True, exist_ok=True)
        os.environ[key] = str(folder)
    yield
    for key, value in previous.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
