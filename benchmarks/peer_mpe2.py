"""MPE2's formation envs on this machine, for the performance table (MPE2 is not our dependency).

    python3 -m venv /tmp/mpeenv && /tmp/mpeenv/bin/pip install mpe2
    /tmp/mpeenv/bin/python benchmarks/peer_mpe2.py

`simple_formation_v2` and `simple_line_v2` (mpe2 1.2.0 on PyPI; notes/peers.md measured their
v1 from the MPE2 source), N = 4 agents, discrete actions drawn at random, no learning: the median
over 5 repetitions of 3000 steps after 1000, in env-steps per CPU second of this process.
"""

import statistics
import time

from mpe2 import simple_formation_v2, simple_line_v2


def main() -> None:
    for name, module in (("simple_formation_v2", simple_formation_v2), ("simple_line_v2", simple_line_v2)):
        env = module.parallel_env(N=4, max_cycles=10**9)
        env.reset(seed=0)
        spaces = {agent: env.action_space(agent) for agent in env.agents}
        for i, space in enumerate(spaces.values()):
            space.seed(i)

        def run(n: int) -> None:
            for _ in range(n):
                env.step({agent: spaces[agent].sample() for agent in env.agents})

        run(1000)
        times = []
        for _ in range(5):
            start = time.process_time()
            run(3000)
            times.append(time.process_time() - start)
        print(f"{name}: N=4, random discrete actions, no learning: {3000 / statistics.median(times):.0f} env-steps per CPU second")


if __name__ == "__main__":
    main()
