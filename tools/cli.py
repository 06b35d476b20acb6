"""The `spl` command: one entry point, one subcommand per tool.

Each subcommand lives with the code it drives and is a function `command(argv: list[str]) -> int`
(exit code); this table only names them.
"""

from __future__ import annotations

import faulthandler
import importlib
import os
import signal
import sys
import time

COMMANDS: dict[str, tuple[str, str]] = {
    "match": ("tools.launcher", "Run a whole match: field server, game controller and eight agents"),
    "field-server": ("field_server.process", "Run the PyBullet field server on its own"),
    "gamecontroller": ("gamecontroller.process", "Run the game controller on its own"),
    "gc": ("gamecontroller.manual", "Manual referee: penalize, unpenalize, goal, state, kickoff in a running match"),
    "agent": ("agent.process", "Run one robot's agent process"),
    "params": ("tools.params", "Every module parameter: default, unit, effective value and source"),
    "replay": ("agent.interfaces.replay", "Run a recorded agent log back through the agent's logic"),
    "hosts": ("tools.hosts", "Network hosts (namespaces on a private bridge) for a match across hosts: up, down, status (root)"),
    "router": ("tools.router", "Run the router of one secure match (processes on several machines)"),
    "log-info": ("logs.info", "Summarize an MCAP log: channels, counts, time range"),
    "referee-log": ("tools.referee_log", "The referee's decisions in a field.mcap: penalties with evidence, goals, outs"),
    "accuracy": ("tools.accuracy", "Agents' pose and ball errors against the truth in a match folder"),
    "roles": ("tools.roles", "Per team, the share of playing time with no chaser, one, two or more, in a match folder"),
    "kicks": ("tools.kicks", "What the kicks of a match did: the kick, full or fast, the nearest opponent, the ball's travel"),
    "bench": ("bench.run", "Benchmarks printing JSON figures (match, vision, teamcomm, ...)"),
    "fuzz": ("tools.fuzz", "Hostile input against every receive path of every process (hypothesis), figures as JSON"),
    "vision": ("tools.vision.frame", "Run vision on a saved frame and print detections"),
    "vision-eval": ("tools.vision.evaluation", "Evaluate vision on rendered scenes against the truth"),
    "colortable": ("tools.vision.colortable_build", "Build a colour table (rendered frames, own images, a robot log) or draw one"),
    "loc-eval": ("tools.localization.evaluation", "Evaluate localization in scripted scenarios"),
    "calibrate-kick": ("tools.motion.calibration", "Calibrate the kick engine's distance model"),
    "view": ("tools.view", "Pictures and videos: a match from above (spl view RUNDIR), the kick region"),
    "sim": ("tools.sim.cli", "Play a headless game in one process (behaviour simulation), pictures, scenarios"),
    "sweep": ("tools.sim.sweep", "Many headless games per parameter setting: wins, draws, losses with intervals"),
}


def usage() -> str:
    width = max(len(c) for c in COMMANDS)
    lines = ["usage: spl <command> [options]", "", "commands:"]
    lines += [f"  {name:<{width}}  {desc}" for name, (_, desc) in COMMANDS.items()]
    lines += ["", "spl <command> --help shows the options of one command."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"spl: unknown command {name!r} (spl --help lists the commands)", file=sys.stderr)
        return 2
    launcher = os.environ.pop("SPL_LAUNCHER_PID", "")
    if launcher.isdigit():
        from spl.cliutil import die_with_parent

        die_with_parent(int(launcher))  # started by `spl match`: never outlive it
    # `kill -USR2 PID` prints every thread's Python stack to the process's stderr and lets it run
    # on: the way to see where a process that does not stop is waiting
    faulthandler.register(signal.SIGUSR2, all_threads=True, chain=False)
    module = importlib.import_module(COMMANDS[name][0])
    profile_dir = os.environ.get("SPL_PROFILE")
    try:
        if profile_dir:
            # SPL_PROFILE=DIR: write a cProfile of this command to DIR/<command>-<pid>.prof
            # (SPL_PROFILE_CLOCK=cpu: the main thread's CPU time instead of the wall clock, so time
            # spent waiting or descheduled on a busy machine does not count)
            import cProfile

            os.makedirs(profile_dir, exist_ok=True)
            cpu_clock = os.environ.get("SPL_PROFILE_CLOCK", "wall") == "cpu"
            prof = cProfile.Profile(time.thread_time) if cpu_clock else cProfile.Profile()
            try:
                return int(prof.runcall(module.command, rest) or 0)
            finally:
                prof.dump_stats(os.path.join(profile_dir, f"{name}-{os.getpid()}.prof"))
        code = int(module.command(rest) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at interpreter exit
        return code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader of stdout went away (`spl log-info ... | head`): stop quietly
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        print(f"spl {name}: error: output closed before the end (broken pipe)", file=sys.stderr)
        return 141


if __name__ == "__main__":
    sys.exit(main())
