"""``synth play SPEC``: a local web page where a person moves the target by the arrow keys while the
planner patrols under the surveillance guard (paper section VII-A; docs/planner.md)."""

from __future__ import annotations

import argparse
import sys

from synth.cli.common import EXIT_OK, SEED, add_spec_args, bounded_int, load, say, solve_log
from synth.errors import SynthError

NAME = "play"
HELP = "a local web page: move the target by the arrow keys against the planner"
PORT = bounded_int("--port", 0, 65535)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_spec_args(p)
    p.add_argument("--port", type=PORT, default=8017, help="port (default 8017; 0: any free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--planner", choices=("receding", "paper"), default="receding")
    p.add_argument("--seed", type=SEED, default=None, help="seed of the target's start")


def objective_text(problem) -> str:
    parts = []
    if problem.objective in ("G", "G+GF"):
        parts.append(f"G p_{problem.k}")
    if problem.objective in ("GF", "G+GF"):
        parts.append(f"GF p_{problem.k_live}")
    parts += [f"GF agent in {g.text}" for g in problem.goals]
    return " & ".join(parts)


def run(args: argparse.Namespace) -> int:
    if not args.host.strip():  # checked before any work: '' would bind every interface
        raise SynthError("--host: an empty address; give 127.0.0.1 (this machine) or an "
                         "interface's address (0.0.0.0 or :: for every interface)")
    from synth.cli.simulate import make_controller
    from synth.plan.planner import vantage_cells
    from synth.plan.views import ViewTable
    from synth.play.server import PlayServer
    from synth.play.session import PlaySession
    from synth.solve.backends import choose_backend, winning_region

    say(f"building the game of {args.spec}")
    problem = load(args)
    say(f"solving ({problem.game.n_states:,} states)")
    res = winning_region(problem, choose_backend(problem), log=solve_log(problem),
                         dense=problem.team is None)
    sol = res.solution
    if not sol.realizable:
        raise SynthError("the spec is unrealizable from its initial state: nothing to play",
                         file=problem.spec.file)
    seed = args.seed if args.seed is not None else int(problem.planner.get("seed", 0))
    if problem.team is not None:  # against the team's patrol (docs/teams.md)
        from synth.play.team_session import TeamPlaySession

        if args.planner != "receding":
            raise problem.spec.error("--planner is for one agent: a team plays with its own "
                                     "planner (docs/teams.md)", problem.spec.agents[1].pos)
        session = TeamPlaySession(problem, res.region, problem.grid, K=problem.patrol_window,
                                  seed=seed, title=problem.name,
                                  objective=objective_text(problem))
    else:
        views = ViewTable(problem.grid, vantage_cells(problem.game, problem.grid),
                          problem.visibility)
        views.fill()

        def controller():
            ctrl, _ = make_controller(problem, sol, planner=args.planner, gain="exact",
                                      baseline=False, views=views)
            return ctrl

        session = PlaySession(problem.game, sol, problem.grid, controller,
                              K=problem.patrol_window, seed=seed,
                              visibility=problem.visibility, title=problem.name,
                              objective=objective_text(problem))
    try:
        server = PlayServer(session, args.host, args.port)
    except OSError as exc:
        raise SynthError(f"--port: cannot listen on {args.host}:{args.port}: {exc.strerror}"
                         ) from None
    print(f"synth play: {server.url}  (Ctrl-C stops)", flush=True)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        every = " (every interface)" if args.host in ("0.0.0.0", "::") else ""
        say(f"note: listening on {args.host}{every}: other machines can reach this page")
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        sys.stderr.write("stopped\n")
    finally:
        server.server_close()
    return EXIT_OK
