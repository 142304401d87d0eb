"""
What one message between two processes costs on this machine: the round trip of a small message through a
``multiprocessing`` pipe (what ``SubprocVecEnv`` uses) and through two semaphores (what ``SharedMemoryVecEnv``
uses), sleeping or busy-waiting, and what pickling a Walker2d step's messages costs with NumPy's reducers and
with ``SharedMemoryVecEnv``'s. Medians of 5 rounds; run it on an otherwise idle machine:

    python docs/benchmarks/speed_shm/messaging.py > docs/benchmarks/speed_shm/messaging.txt
"""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import statistics
import time
from typing import Any

import numpy as np

N_MESSAGES = 5000
ROUNDS = 5


# The timed loops are written out in each function, not shared through a helper: a function call per message
# would be part of what is timed (it is about as long as a busy-waited round trip).


def _echo_pipe(conn: Any) -> None:
    while (message := conn.recv()) is not None:
        conn.send(message)


def _echo_semaphores(request: Any, answer: Any, spin: bool) -> None:
    while True:
        if spin:
            while not request.acquire(False):
                pass
        else:
            request.acquire()
        answer.release()


def _pipe_round_trip_us(ctx: Any) -> float:
    here, there = ctx.Pipe()
    process = ctx.Process(target=_echo_pipe, args=(there,), daemon=True)
    process.start()
    message = np.zeros(17)
    here.send(message)
    here.recv()
    start = time.perf_counter()
    for _ in range(N_MESSAGES):
        here.send(message)
        here.recv()
    elapsed = time.perf_counter() - start
    here.send(None)
    process.join()
    return 1e6 * elapsed / N_MESSAGES


def _semaphore_round_trip_us(ctx: Any, spin: bool) -> float:
    request, answer = ctx.Semaphore(0), ctx.Semaphore(0)
    process = ctx.Process(target=_echo_semaphores, args=(request, answer, spin), daemon=True)
    process.start()

    def wait() -> None:
        if spin:
            while not answer.acquire(False):
                pass
        else:
            answer.acquire()

    request.release()
    wait()
    start = time.perf_counter()
    for _ in range(N_MESSAGES):
        request.release()
        wait()
    elapsed = time.perf_counter() - start
    process.terminate()
    process.join()
    return 1e6 * elapsed / N_MESSAGES


def _per_call_us(function: Any) -> float:
    start = time.perf_counter()
    for _ in range(N_MESSAGES):
        function()
    return 1e6 * (time.perf_counter() - start) / N_MESSAGES


def main() -> None:
    import gymnasium as gym
    from stable_baselines3.common.monitor import Monitor

    from sb3_trpo_replay.vec_env import _PackedLayout, dumps

    ctx = mp.get_context("forkserver")
    env = Monitor(gym.make("Walker2d-v5"))
    env.reset(seed=0)
    obs, reward, _, _, info = env.step(env.action_space.sample())
    info["TimeLimit.truncated"] = False
    step_answer = (obs, reward, False, info, {})  # what SubprocVecEnv's worker sends back each step
    step_command = ("step", env.action_space.sample())
    numpy_pickle = pickle.dumps(step_answer, protocol=pickle.HIGHEST_PROTOCOL)
    fast_pickle = dumps(step_answer)
    # SharedMemoryVecEnv's step answer after the first: the observation as raw bytes, reward, done and info packed
    packed = _PackedLayout(reward, info, 1 << 18)
    assert packed.struct is not None
    packed_struct = packed.struct
    packed_buffer = bytearray(packed_struct.size)

    def pack() -> None:  # what the subprocess does to a step answer that fits the layout
        if packed.fits(reward, info):
            packed_struct.pack_into(packed_buffer, 0, reward, False, *info.values())

    rows = {
        "pipe round trip (SubprocVecEnv's channel), small array": lambda: _pipe_round_trip_us(ctx),
        "semaphore round trip, sleeping": lambda: _semaphore_round_trip_us(ctx, spin=False),
        "semaphore round trip, busy-waiting": lambda: _semaphore_round_trip_us(ctx, spin=True),
        "pickle.dumps of a step command": lambda: _per_call_us(lambda: pickle.dumps(step_command, protocol=5)),
        "vec_env.dumps of a step command": lambda: _per_call_us(lambda: dumps(step_command)),
        "pickle.dumps of a step answer (obs, reward, done, info, reset info)": lambda: _per_call_us(
            lambda: pickle.dumps(step_answer, protocol=5)
        ),
        "vec_env.dumps of the same": lambda: _per_call_us(lambda: dumps(step_answer)),
        "pickle.loads of NumPy's pickle of the step answer": lambda: _per_call_us(lambda: pickle.loads(numpy_pickle)),
        "pickle.loads of vec_env.dumps' pickle of it": lambda: _per_call_us(lambda: pickle.loads(fast_pickle)),
        "packing reward, done and info (SharedMemoryVecEnv's later step answers)": lambda: _per_call_us(pack),
        "unpacking them": lambda: _per_call_us(lambda: packed.unpack(packed_buffer, 0)),
    }
    from sb3_trpo_replay.benchmark.runner import collect_versions

    versions = collect_versions()
    print(f"Microseconds per message (median of {ROUNDS} rounds of {N_MESSAGES}); Walker2d-v5 step messages;")
    print(f"sb3-trpo-replay git {versions.get('git_commit')}, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")
    print()
    print("| what | us |")
    print("|---|---|")
    for name, measure in rows.items():
        print(f"| {name} | {statistics.median(measure() for _ in range(ROUNDS)):.1f} |")


if __name__ == "__main__":
    main()
