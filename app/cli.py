"""The relscene command line: parse, call one library function, print or write."""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading

from relscene import __version__
from relscene.files import check_output_file, check_output_folder, make_folder, write_all, write_atomic
from relscene.profiles import friction_margin_ok
from relscene.relations.errors import PlannerError, RelsceneError
from relscene.relations.graph import graph_to_dot, graph_to_graphml
from relscene.relations.loader import dump_scene, load_scene
from relscene.relations.units import MAX_TOLERANCE_M
from relscene.solvers.supp import MODELS


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line: 'relscene CMD: error: ... (see relscene CMD --help)', exit 2.

    Options are taken only as written in full: an abbreviation (``--samp``) is refused with the option it is close
    to, so that a script's options do not change meaning when an option is added.
    """

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _refuse(args, message: str):
    """Refuse an option value found wrong after parsing, as argparse refuses one (one line, exit 2)."""
    OneLineParser(prog=f"relscene {args.command}").error(message)


def _did_you_mean(parser: argparse.ArgumentParser, command: str, extra: list[str]) -> str:
    """' (did you mean --model?)' for the first unrecognized option close to one of the command's, else ''."""
    import difflib

    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    options = sorted(o for o in sub._option_string_actions if o.startswith("--"))
    for word in extra:
        if word.startswith("--"):
            close = difflib.get_close_matches(word.split("=", 1)[0], options, n=1)
            if close:
                return f" (did you mean {close[0]}?)"
    return ""


def _emit(text: str, out: str | None, say: bool = True) -> None:
    """The command's output on stdout, or written to out (then 'wrote OUT' on stdout, unless say is False)."""
    from relscene.progress import done

    done()  # the command's bars are cleared before its output
    if out:
        write_atomic(out, text)
        if say:  # every command that writes a file says so
            print(f"wrote {out}")
    else:
        sys.stdout.write(text)


def _number_arg(kind, ok, expected: str):
    """An argparse type: text -> kind(text), refused with 'expected <expected>, got ...' unless ok(value)."""

    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return parse


_positive_int = _number_arg(int, lambda v: v >= 1, "a positive integer")
_nonnegative_int = _number_arg(int, lambda v: v >= 0, "an integer >= 0")
_nonnegative_float = _number_arg(float, lambda v: 0 <= v < float("inf"), "a number >= 0")
_positive_float = _number_arg(float, lambda v: 0 < v < float("inf"), "a positive number")
_margin = _number_arg(float, friction_margin_ok, "a number in [0, 1)")


def _plan_variant(text: str) -> str:
    """An argparse type: a plan variant's label (physics.validate.PlanVariant), written the canonical way."""
    from relscene.validation import PlanVariant

    try:
        variant = PlanVariant.parse(text)
    except ValueError:
        variant = None
    if (
        variant is None
        or variant.model not in MODELS
        or variant.support_sets < 1
        or variant.together < 1
        or not friction_margin_ok(variant.friction_margin)
    ):
        raise argparse.ArgumentTypeError(
            f"expected model[-setsK][-marginM][-pilecheck][-physicscheck][-togetherK] with model one of {', '.join(MODELS)}, got {text!r}"
        )
    return variant.label


def _add_profile(p: argparse.ArgumentParser) -> None:
    from relscene.profiles import PROFILES

    p.add_argument(
        "--profile",
        choices=tuple(PROFILES),
        help="named settings: "
        + "; ".join(f"{n}: {pr.use}" for n, pr in PROFILES.items())
        + " (default: paper; explicit flags override it)",
    )


def _add_model_options(p: argparse.ArgumentParser) -> None:
    _add_profile(p)
    p.add_argument("--model", choices=MODELS, help="equilibrium model for SUPP (default: the profile's; paper)")
    p.add_argument("--mu-max", type=_positive_float, help="maximal friction factor (default: the scene's mu_max)")
    p.add_argument(
        "--jobs",
        type=_positive_int,
        help="worker processes for SUPP (default: 1 for the paper and cone models with pairwise SUPP; else, and for samples, all cores)",
    )
    _add_support_sets(p)
    _add_friction_margin(p)
    _add_uncertain_poses(p)


_probability = _number_arg(float, lambda v: 0 < v <= 1, "a number in (0, 1]")
_contact_tolerance = _number_arg(float, lambda v: 0 < v <= MAX_TOLERANCE_M, f"a contact tolerance in metres, in (0, {MAX_TOLERANCE_M:g}]")


def _add_uncertain_poses(p: argparse.ArgumentParser) -> None:
    """Options for scenes whose poses come from a camera (issue 21, docs/perception.md)."""
    from relscene.analysis import POSE_DEFAULTS as D
    from relscene.analysis import PRELOADS
    from relscene.solvers.supp import ELASTIC_SOLVERS

    p.add_argument(
        "--preload",
        choices=PRELOADS,
        default=D.preload,
        help="elastic model's pre-load: overlap (poses exact, compliance), equilibrium (the pile's own), none; "
        f"auto: overlap for a scene with compliance and no uncertainty, equilibrium with uncertainty, else none (default: {D.preload})",
    )
    p.add_argument(
        "--samples",
        type=_nonnegative_int,
        default=D.samples,
        metavar="N",
        help=f"scene with uncertainty: pose samples for P(SUPP) (default {D.samples}; 0: none)",
    )
    seed = D.sample_seed
    p.add_argument("--sample-seed", type=_nonnegative_int, default=seed, metavar="S", help=f"seed of the pose samples (default {seed})")
    p.add_argument(
        "--supp-threshold",
        type=_probability,
        default=D.supp_threshold,
        metavar="P",
        help=f"sampled scenes: the PDDL and plans take SUPP where P(SUPP) >= P (default {D.supp_threshold:g}, measured in "
        "docs/perception.md; the JSON's supp is always p >= 0.5)",
    )
    p.add_argument(
        "--refine-poses",
        type=_contact_tolerance,
        metavar="TOL",
        help="scene with uncertainty: move the camera's poses to close their contacts (relations/refine.py), then take "
        "contacts within TOL metres, the tolerance of exact poses (docs/perception.md; default: off)",
    )
    p.add_argument(
        "--elastic-solver",
        choices=ELASTIC_SOLVERS,
        default=D.elastic_solver,
        help="how the elastic model's equations are solved: batch (every question of a scene in one vectorised solve) "
        f"or minpack (scipy per question, the solver before; docs/perception.md compares them) (default: {D.elastic_solver})",
    )


def _uncertain_pose_options(args) -> dict:
    return {
        "elastic_solver": args.elastic_solver,
        "preload": args.preload,
        "samples": args.samples,
        "sample_seed": args.sample_seed,
        "supp_threshold": args.supp_threshold,
        "refine_poses": args.refine_poses,
    }


def _add_friction_margin(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--friction-margin",
        type=_margin,
        metavar="M",
        help="decide SUPP with (1 - M) * mu_max: a block counts as held only if it stays with a share M "
        "of its friction gone (default: the profile's; 0)",
    )


def _add_support_sets(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--support-sets",
        type=_positive_int,
        metavar="K",
        help="also find sets of up to K neighbours that support a block only together, and plan with them "
        "(default: the profile's; 1, pairwise SUPP only, as the paper)",
    )


def _analysis(args):
    from relscene.analysis import analyze

    return analyze(
        load_scene(args.scene),
        profile=args.profile,
        model=args.model,
        mu_max=args.mu_max,
        jobs=args.jobs,
        support_sets=args.support_sets,
        friction_margin=args.friction_margin,
        pile_check=getattr(args, "pile_check", None),
        physics_check=getattr(args, "physics_check", None),
        progress=sys.stderr.isatty(),
        **_uncertain_pose_options(args),
    )


def cmd_analyze(args) -> int:
    from relscene.report import document, dumps, graph, summary

    if args.json and args.format not in (None, "json"):
        _refuse(args, f"argument --json: not allowed with --format {args.format}")
    if args.output:
        check_output_file(args.output)
    a = _analysis(args)
    scene = a.scene
    if args.format == "graphml":
        text = graph_to_graphml(graph(a), scene.name)
    elif args.format == "dot":
        text = graph_to_dot(graph(a), scene.name)
    elif args.json or args.format == "json":
        text = dumps(document(a))
    else:
        text = summary(a)
    _emit(text, args.output)
    return 0


def cmd_export(args) -> int:
    import os

    from relscene.planning import export_files, task_of

    check_output_folder(args.output)
    from relscene.progress import stage

    a = _analysis(args)
    with stage("task and files", sys.stderr.isatty()):
        files = export_files(a, task_of(a, args.goal or (), args.together))
    make_folder(args.output)
    write_all(args.output, files)  # every destination checked before the first is written
    _emit(f"wrote {', '.join(os.path.join(args.output, n) for n in files)}\n", None)
    return 0


EXIT_NO_SAFE_SEQUENCE = 3


class PILE_DEFAULTS:
    size = (0.12, 0.4)
    mass = (1.0, 10.0)
    friction = (0.5, 0.8)


FIG6_QUICK_TAKES = "about 20 s with --jobs 1"  # measured 21 s (2 cores, shared): relscene bench fig6 --quick --jobs 1


def _add_checks(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--pile-check",
        action=argparse.BooleanOptionalAction,
        help="also check each removal with every present block free at once (compliant multi-body model); "
        "refused removals wait, and the order stops where every one left is refused (default: the profile's; off)",
    )
    p.add_argument(
        "--physics-check",
        action=argparse.BooleanOptionalAction,
        help="also simulate each removal in MuJoCo with every present block free, and refuse it if a block "
        "moves by 1 cm or 5 deg within a second (physics in the loop; slower; default: the profile's; off)",
    )


def _add_together(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--together",
        type=_positive_int,
        default=1,
        metavar="K",
        help="allow a step that takes up to K blocks at once (a support cycle, a support set with its target, "
        "a block with one it supports), reachable and with nothing outside it depending on them "
        "(default 1: one at a time, as the paper)",
    )


def _plan_text(plan, checks) -> list[str]:
    """The plan's first lines: status, what it was checked against, its steps with their corridors."""
    named = checks.names
    valid = "plan valid against the relations" if plan.pddl_valid else "plan NOT valid against the relations"
    lines = [
        f"status: {plan.status} ({plan.planner or 'no planner needed'}; {valid}"
        + (f"; removal checks: {', '.join(named)})" if named else "; no removal checks)")
    ]
    lines.append("safe unloading order (first removed first): " + (", ".join(plan.plan) or "nothing to remove"))
    if any(len(g) > 1 or via == "door" for g, via in plan.steps):  # by the top, one at a time: the order says it all
        lines.append("steps: " + "; ".join(f"{' + '.join(g)} by {via}" for g, via in plan.steps))
    if plan.by_check:
        groups = "; ".join(" + ".join(plan.steps[t][0]) for t in plan.by_check)
        lines.append(f"taken together because a removal check refused a member alone: {groups}")
    return lines


def _left_text(left: dict) -> str:
    why = {
        "refused": "refused by the removal checks",
        "support-cycle": "support cycle with {}, larger than --together",
        "supports": "holds {}, left behind",
        "support-set": "last of a support set of {}",
        "corridor": "every corridor blocked by {}",
        "budget": "allowed, but the search had no checks left to ask",
        "waits": "waits for {} (the relations check's order)",
    }
    refused_with = "refused by the removal checks, taken out with {}"  # refused only as a member of group steps
    text = {b: (refused_with if r["why"] == "refused" and "with" in r else why[r["why"]]) for b, r in left.items()}
    return "left: " + "; ".join(f"{b}: {text[b].format(', '.join(r.get('with', ())))}" for b, r in left.items())


def cmd_plan(args) -> int:
    from relscene.planning import plan_document, plan_of
    from relscene.report import dumps

    if args.output:
        check_output_file(args.output)
    a = _analysis(args)
    plan, checks = plan_of(
        a,
        args.goal or (),
        args.planner,
        args.encoding,
        together=args.together,
        progress=sys.stderr.isatty(),
        relations_check=args.relations_check,
    )
    doc = plan_document(a, plan, checks)
    if args.json:
        text = dumps(doc)
    else:
        lines = [f"profile {a.profile}: {a.settings.describe()}", *_plan_text(plan, checks)]
        if a.supp and a.supp.inconsistent:
            lines.append(
                f"warning: {len(a.supp.inconsistent)} blocks without an equilibrium as observed in the model (their relations"
                " are the cone model's, or unknown; `analyze` says why): " + ", ".join(t for t, _ in a.supp.inconsistent)
            )
        if plan.status != "solved":
            if plan.cycles:  # with support sets, blocks can also hold each other without a cycle
                lines.append("support cycles: " + "; ".join(" <-> ".join(c) for c in plan.cycles))
            if plan.blocked:
                lines.append("cannot be removed safely: " + ", ".join(plan.blocked))
            if plan.refused:
                lines.append("refused by the removal checks: " + ", ".join(plan.refused))
            if plan.left:
                lines.append(_left_text(plan.left))
        if checks.relations is not None:
            relations = f"relations check: removals refused on the way: {checks.relations.refusals}"
            if plan.orders > 1:
                waits = ", ".join(f"{y} after {b}" for y, b in plan.waits) or "none kept"
                relations += f"; orders made: {plan.orders} (where one got stuck; kept with {waits})"
            lines.append(relations)
        if checks.pile is not None:
            pile = checks.pile
            lines.append(
                f"pile check: removals refused on the way: {pile.refusals}"
                + (
                    "; helped as observed (the model cannot balance them; share of the weight): "
                    + ", ".join(f"{b} {h:.3f}" for b, h in pile.helped.items())
                    if pile.helped
                    else ""
                )
            )
        if checks.physics is not None:
            physics = checks.physics
            lines.append(
                f"physics check: removals refused on the way: {physics.refusals} of {physics.trials} simulated"
                + (
                    "; last refusal of each moved: " + "; ".join(f"{b}: {', '.join(m)}" for b, m in physics.as_dict()["moved_by"].items())
                    if physics.moved_by
                    else ""
                )
            )
        text = "\n".join(lines) + "\n"
    _emit(text, args.output)
    return 0 if plan.status == "solved" else EXIT_NO_SAFE_SEQUENCE


def _scheduler(text: str) -> str:
    from relscene.runners import SCHEDULER_EXPECTED, scheduler_ok

    if not scheduler_ok(text):
        raise argparse.ArgumentTypeError(f"expected {SCHEDULER_EXPECTED}, got {text!r}")
    return text


def _add_scheduler(p: argparse.ArgumentParser, which: str = "") -> None:
    p.add_argument(
        "--scheduler",
        type=_scheduler,
        metavar="ADDRESS",
        help=f"{which}run each scene as a task on the Dask scheduler at ADDRESS (tcp://HOST:8786), or on local:N, "
        "a cluster of N worker processes started here; the outputs are the same bytes (default: local processes, --jobs)",
    )


def cmd_batch(args) -> int:
    from relscene.batch import failed_scenes, run_batch

    check_output_folder(args.output)
    code = run_batch(args.batch, args.output, jobs=args.jobs, progress=sys.stderr.isatty(), scheduler=args.scheduler)
    total, failed = failed_scenes(args.output)
    folders = (
        "a folder per scene" if not failed else f"the folders of {total - failed} of {total} scenes ({failed} failed, see summary.csv)"
    )
    _emit(f"wrote {os.path.join(args.output, 'summary.csv')} and {folders} in {args.output}\n", None)
    return code


def _planner_name(text: str) -> str:
    from relscene.pddl.planners import installed_planners

    names = installed_planners()
    if text not in names:
        raise argparse.ArgumentTypeError(f"invalid choice: {text!r} (installed planners: {', '.join(names)})")
    return text


def _pile_config(args):
    from dataclasses import replace

    from relscene.physics.pile import PileConfig

    cfg = PileConfig()
    if args.config:
        from relscene.relations.loader import Checker, parse_yaml, read_text

        data = parse_yaml(read_text(args.config), args.config)
        c = Checker(args.config)
        c.mapping(data, "", ("size", "mass", "friction", "tilt_deg", "per_round", "tolerance"))
        values = {}
        for key in ("size", "mass", "friction"):
            if key in data:
                lo, hi = c.vector(data[key], key, 2, "positive numbers (min, max)", positive=True)
                if lo > hi:
                    c.fail(key, f"expected min <= max, got {data[key]}")
                values[key] = (float(lo), float(hi))
        for key in ("tilt_deg", "tolerance"):
            if key in data:
                values[key] = c.number(data[key], key, nonnegative=True)
        if "per_round" in data:
            values["per_round"] = max(1, int(c.number(data["per_round"], "per_round", positive=True)))
        cfg = replace(cfg, **values)
    for key in ("size", "mass", "friction"):
        if getattr(args, key):
            cfg = replace(cfg, **{key: tuple(getattr(args, key))})
    return cfg


def _check_generate(args) -> None:
    """Refuse generator option values that would make a scene relscene rejects, or that the kind ignores."""
    from relscene.wall import MAX_JITTER_SHARE, WALL_TOLERANCE

    unused = {
        "pile": ("jitter", "shift"),
        "wall": ("size", "mass", "friction", "config", "shift"),
        "container": ("jitter", "mass", "friction", "config"),
    }[args.kind]
    for key in unused:
        if getattr(args, key) is not None:
            _refuse(args, f"argument --{key}: not used by --kind {args.kind}")
    for key in ("size", "mass", "friction"):
        if getattr(args, key) and getattr(args, key)[0] > getattr(args, key)[1]:
            lo, hi = getattr(args, key)
            _refuse(args, f"argument --{key}: expected MIN <= MAX, got {lo:g} {hi:g}")
    if args.jitter is not None and args.jitter > MAX_JITTER_SHARE * WALL_TOLERANCE:
        _refuse(
            args,
            f"argument --jitter: expected at most {MAX_JITTER_SHARE * WALL_TOLERANCE:g} m (a quarter of the wall's "
            f"{WALL_TOLERANCE:g} m contact tolerance: more makes neighbours gap or interpenetrate), got {args.jitter:g}",
        )
    if args.noise:
        _check_noise(args)
    if args.output:
        check_output_file(args.output)


def _check_noise(args, scene=None) -> None:
    """Refuse a --noise the perceived file could not carry: its uncertainty (a / sqrt 3, d / sqrt 3) beyond the
    loader's bounds, or its contact tolerance (relations.noise.noise_tolerance, with the pile's half edges once it
    exists, else none) beyond MAX_TOLERANCE_M: the file would be written and then refused by every command."""
    from relscene.relations.loader import MAX_ANGLE_SD, MAX_POSITION_SD
    from relscene.relations.noise import noise_tolerance

    a, d = args.noise
    max_a = min(MAX_POSITION_SD * 3**0.5, MAX_TOLERANCE_M / 2)  # the tolerance 2 a + ... bounds a before the sd does
    if a > max_a or d / 3**0.5 > MAX_ANGLE_SD:
        _refuse(
            args,
            f"argument --noise: expected POS_M up to {max_a:g} m and ANGLE_DEG up to {MAX_ANGLE_SD * 3**0.5:.4g} deg "
            f"(a camera's, in metres and degrees), got {a:g} {d:g}",
        )
    need = 2 * a if scene is None else noise_tolerance(scene, a, d)
    if need > MAX_TOLERANCE_M:
        _refuse(
            args,
            f"argument --noise: {a:g} m and {d:g} deg need a contact tolerance of {need:g} m, above the "
            f"{MAX_TOLERANCE_M:g} m a scene may have (2 POS_M + 2 x half edge x ANGLE, in metres and radians)",
        )


def _container(args):
    """The container scene of generate --kind container; bad option values exit 2 with one line naming the option."""
    from relscene.container import CartonSizes, container_scene, max_shift

    sizes = CartonSizes()
    if args.size:
        lo, hi = args.size
        if not lo <= hi <= 1.0:
            raise argparse.ArgumentTypeError(f"--size: expected MIN <= MAX <= 1 (metres), got {lo:g} {hi:g}")
        sizes = CartonSizes.uniform(lo, hi)
    if not 0 <= (args.shift or 0.0) <= max_shift(sizes):
        raise argparse.ArgumentTypeError(
            f"--shift: expected metres in [0, {max_shift(sizes):g}] (a tenth of the smallest carton edge), got {args.shift:g}"
        )
    try:
        return container_scene(args.blocks, args.seed, shift=args.shift or 0.0, sizes=sizes)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--{exc}") from None


def cmd_generate(args) -> int:
    _check_generate(args)
    if args.noise and (args.kind != "pile" or not args.output):
        print("relscene: --noise: needs --kind pile and -o (the clean pile is written beside the output)", file=sys.stderr)
        return 2
    if args.kind == "container":
        try:
            scene = _container(args)
        except argparse.ArgumentTypeError as exc:
            print(f"relscene: {exc}", file=sys.stderr)
            return 2
    elif args.kind == "wall":
        from relscene.wall import wall_scene

        scene = wall_scene(args.blocks, args.seed, jitter=args.jitter or 0.0)
    else:
        from relscene.physics.pile import pile_scene
        from relscene.progress import bar

        with bar(args.blocks, "pile", "box", enabled=sys.stderr.isatty()) as b:
            scene = pile_scene(args.blocks, args.seed, _pile_config(args), progress=b.update)
        if args.noise:  # the perceived pile; the clean one is kept beside it
            from dataclasses import replace

            from relscene.relations.noise import perceived

            _check_noise(args, scene)
            clean = _clean_path(args.output)
            truth = scene
            scene = perceived(replace(scene, source=clean), *args.noise, args.seed)
            write_atomic(clean, dump_scene(truth))  # after the perceived pile, so that a refused one leaves no file
    _emit(dump_scene(scene), args.output, say=False)
    if args.output:
        print(f"wrote {args.output} ({len(scene.movable_ids)} movable blocks)")
    if args.noise:
        u = scene.uncertainty
        print(
            f"  perceived: moved up to {args.noise[0]:g} m per axis and turned up to {args.noise[1]:g} deg; uncertainty "
            f"{u.position:.3g} m, {u.angle_deg:.3g} deg (the uniform draws' standard deviations, a / sqrt 3); "
            f"contact tolerance {scene.tolerances.distance:g} m; the clean pile: {_clean_path(args.output)}"
        )
    return 0


def _clean_path(output: str) -> str:
    """noisy.yaml -> noisy.clean.yaml: where generate --noise keeps the clean scene."""
    root, ext = os.path.splitext(output)
    return root + ".clean" + (ext or ".yaml")


def cmd_validate(args) -> int:
    from dataclasses import replace

    from relscene.report import dumps
    from relscene.validation import PlanVariant, validate_scene

    if args.output:
        check_output_file(args.output)
    scene = load_scene(args.scene)
    if args.mu_max:
        scene = replace(scene, mu_max=args.mu_max)
    truth = None
    if args.truth:  # the clean scene judges the (noisy) scene's relations and plans
        from relscene.validation import same_blocks

        truth = load_scene(args.truth)
        truth = replace(truth, mu_max=args.mu_max) if args.mu_max else truth
        same_blocks(scene, truth)
    from relscene.profiles import resolve

    settings = resolve(
        args.profile,
        model=args.model,
        support_sets=args.support_sets,
        friction_margin=args.friction_margin,
        pile_check=args.pile_check,
        physics_check=args.physics_check,
    )
    variant = PlanVariant(
        settings.model, settings.support_sets, settings.friction_margin, settings.pile_check, settings.physics_check, args.together
    )
    doc = validate_scene(
        scene,
        plan=args.plan,
        plan_models=(variant.label,),
        jobs=args.jobs,
        friction_margin=settings.friction_margin,
        progress=sys.stderr.isatty(),
        truth=truth,
        analysis_options=_uncertain_pose_options(args),
    )
    from relscene.report import pose_settings

    # P(SUPP) and refined poses made the relations judged (a scene with uncertainty): say how, as analyze's settings do
    camera = (args.samples, args.sample_seed, args.supp_threshold, args.refine_poses) if scene.uncertain else (0, None, None, None)
    doc = {"profile": args.profile or "paper", "settings": {**settings.as_dict(), **pose_settings(*camera)}, **doc}
    if args.json:
        text = dumps(doc)
    else:
        lines = [
            f"scene {doc['scene']}: {doc['pairs']} (Z, X) question{'' if doc['pairs'] == 1 else 's'} between movable blocks in contact, "
            + "physics SUPP: "
            + (", ".join(f"{z}->{x}" for z, x in doc["physics_supp"]) or "none")
        ]
        if "truth" in doc:
            lines.append(f"judged in the physics of {doc['truth']} ({args.truth})")
        if doc["unstable"]:
            lines.append("moving in physics even with every neighbour present (left out): " + ", ".join(doc["unstable"]))
        if "friction_margin" in doc:
            lines.append(f"relations decided with a friction margin of {doc['friction_margin']:g} (physics has the scene's friction)")
        for m, c in doc["models"].items():
            lines.append(
                f"{m:5s}: TP {c['tp']} FP {c['fp']} FN {c['fn']} TN {c['tn']}  precision {c['precision']:.3f} "
                f"recall {c['recall']:.3f} F1 {c['f1']:.3f}"
            )
            if c["false_positives"]:
                lines.append("       SUPP here, not in physics: " + ", ".join(f"{z}->{x}" for z, x in c["false_positives"]))
            if c["false_negatives"]:
                lines.append("       SUPP in physics, not here: " + ", ".join(f"{z}->{x}" for z, x in c["false_negatives"]))
        for m, p in doc.get("plans", {}).items():
            lines.append(
                f"plan from the {PlanVariant.parse(m).describe()} ({p['status']}): {', '.join(p['order']) or 'nothing'}; "
                f"moved: {', '.join(p['moved']) or 'none'}; {_disturbing_text(p)}"
            )
        if "top_down" in doc:
            t = doc["top_down"]
            lines.append(f"top-down baseline: moved: {', '.join(t['moved']) or 'none'}; {_disturbing_text(t)}")
            a = doc["left_alone"]
            lines.append(
                f"left alone for {a['seconds']:g} s, nothing removed: moved: {', '.join(a['moved']) or 'none'}; "
                f"seconds within which a block moved: {len(a['disturbing'])}"
            )
        text = "\n".join(lines) + "\n"
    _emit(text, args.output)
    return 0


def _disturbing_text(replayed: dict) -> str:
    """'removals that moved a block within their second: 1 of 3 (A: B, C)'."""
    steps = replayed["disturbing"]
    detail = "; ".join(f"{d['removed']}: {', '.join(d['moved'])}" for d in steps)
    return f"removals that moved a block within their second: {len(steps)} of {replayed['removals']}" + (f" ({detail})" if detail else "")


def cmd_show(args) -> int:
    from relscene.pictures import draw_graph, draw_scene
    from relscene.relations.errors import OutputError

    if args.html is not None:  # the page in the browser (relscene.viewer)
        if args.output or args.graph:
            print(f"relscene: --html {args.html}: give either --html or -o (and --graph only with -o)", file=sys.stderr)
            return 2
        if not args.html.lower().endswith((".html", ".htm")):
            print(f"relscene: --html {args.html}: expected an .html file", file=sys.stderr)
            return 2
        return _show_html(args)
    if not args.output:
        print("relscene: show: give -o PICTURE (.png, .svg or .pdf) or --html PAGE.html", file=sys.stderr)
        return 2
    if not args.output.lower().endswith((".png", ".svg", ".pdf")):
        raise OutputError(args.output, "-o", "expected a .png, .svg or .pdf file name")
    if args.graph and args.plan:  # the graph has no removal order to show
        print(f"relscene: {args.output}: --plan: numbers the blocks of the scene picture; not with --graph", file=sys.stderr)
        return 2
    check_output_file(args.output)
    a = _analysis(args)
    if args.graph:
        draw_graph(a, args.output)
    else:
        steps = None
        if args.plan:
            from relscene.planning import plan_of

            steps = plan_of(a, together=args.together, progress=sys.stderr.isatty())[0].steps
        draw_scene(a, args.output, steps=steps)
    _emit(f"wrote {args.output}\n", None)
    return 0


def _show_html(args) -> int:
    from relscene.viewer_page import page

    check_output_file(args.html, "--html")
    a = _analysis(args)
    plan_doc = None
    if args.plan:
        from relscene.planning import plan_document, plan_of

        # the checks of the profile, or of --pile-check / --physics-check
        plan, checks = plan_of(a, together=args.together, progress=sys.stderr.isatty())
        plan_doc = plan_document(a, plan, checks)
    from relscene.progress import stage

    with stage("page", sys.stderr.isatty()):
        text = page(a, plan_doc, profile=a.profile)
    _emit(text, args.html)
    return 0


def cmd_bench(args) -> int:
    from relscene import bench

    if args.output and args.what in ("fig6", "agreement"):
        make_folder(args.output)
    elif args.output:
        check_output_file(args.output)
    if args.what == "contacts":
        sizes = args.sizes or [100, 500, 2000]
        rows = bench.bench_contacts(sizes, repeats=args.repeats, progress=sys.stderr.isatty())
    elif args.what == "plan":
        rows = bench.bench_plan(
            args.sizes or [100, 500, 2000], jobs=args.jobs, support_sets=args.support_sets, progress=sys.stderr.isatty()
        )
    elif args.what == "fig6":
        from relscene import fig6

        preset = fig6.QUICK if args.quick else fig6.FULL
        out = args.output or "fig6"
        rows = fig6.run(
            out,
            args.sizes or preset["sizes"],
            args.configs or preset["configs"],
            jobs=args.jobs or 1,
            progress=sys.stderr.isatty(),
            scheduler=args.scheduler,
        )
        print(f"wrote {os.path.join(out, 'fig6.csv')} and {os.path.join(out, 'fig6.png')} ({len(rows)} configurations)")
        return 0
    elif args.what == "agreement" and args.noise:  # poses from a camera: noisy rows (docs/perception.md)
        from relscene.study import perception, perception_text

        out = args.output or "agreement"
        seeds = range(args.seed, args.seed + (args.configs or 100))
        rows, totals = perception(os.path.join(out, "scenes"), seeds, samples=args.samples, jobs=args.jobs or 1)
        text = perception_text(totals, seeds)
        write_atomic(os.path.join(out, "perception.jsonl"), "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
        write_atomic(os.path.join(out, "perception.txt"), text)
        sys.stdout.write(text)
        return 0
    elif args.what == "agreement":
        from relscene.study import PLAN_MODELS, agreement

        out = args.output or "agreement"
        rows, totals, docs = agreement(
            os.path.join(out, "scenes"),
            count=args.configs or 100,
            seed=args.seed,
            jobs=args.jobs or 1,
            plans=args.plans or PLAN_MODELS,
            scheduler=args.scheduler,
            progress=sys.stderr.isatty(),
        )
        text = bench.table(rows) + "\n" + bench.totals_text(totals)
        write_atomic(os.path.join(out, "piles.jsonl"), "".join(json.dumps(d, sort_keys=True) + "\n" for d in docs))
        write_atomic(os.path.join(out, "agreement.txt"), text)
        sys.stdout.write(text)
        return 0
    elif args.what == "container":
        try:
            rows = bench.bench_container(
                args.sizes or [100, 500, 2000],
                args.seed,
                args.shift,
                args.size,
                args.jobs or 1,
                plan=args.with_plan,
                repeats=args.repeats,
                progress=sys.stderr.isatty(),
                min_seconds=args.min_seconds,
            )
        except ValueError as exc:  # cartons that do not fit, a shift out of range
            print(f"relscene: bench container: {exc}", file=sys.stderr)
            return 2
        text = bench.table(rows) + "\n" + bench.ratio_text(rows) + bench.ratio_text(rows, "analyze_cpu_s")
        text += bench.ratio_text(rows, "analyze_cpu_min_s")
        if len(rows) >= 2:
            sizes = (rows[0]["blocks"], rows[-1]["blocks"])
            ratio, rounds, per = bench.interleaved_ratio(sizes, args.seed, args.shift, args.size, args.jobs or 1, args.repeats)
            text += f"interleaved, {rounds} rounds of {per} x {sizes[0]} and 1 x {sizes[1]}: "
            text += f"analyze_cpu_min_s({sizes[1]}) / analyze_cpu_min_s({sizes[0]}) = {ratio:.1f}\n"
        _emit(text, args.output)
        return 0
    else:
        sizes = args.sizes or [20, 50, 100, 200]
        rows = bench.bench_supp(sizes, jobs=args.jobs, support_sets=args.support_sets, progress=sys.stderr.isatty())
    _emit(bench.table(rows), args.output)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from relscene.analysis import POSE_DEFAULTS

    parser = OneLineParser(
        prog="relscene",
        description="Contacts, ACT/SUPP relations and safe unloading plans for scenes of boxes.",
    )
    parser.add_argument("--version", action="version", version=f"relscene {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("analyze", help="contacts, ACT and SUPP relations of a scene")
    p.add_argument("scene", help="scene file (YAML)")
    p.add_argument("--json", action="store_true", help="print the JSON document (the same as --format json; default: text)")
    p.add_argument(
        "--format", choices=("text", "json", "graphml", "dot"), help="output format (graphml/dot: the relation graph; default: text)"
    )
    p.add_argument("-o", "--output", help="write to this file instead of standard output (default: standard output)")
    _add_model_options(p)
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("export", help="write domain.pddl, problem.pddl and relations.json")
    p.add_argument("scene", help="scene file (YAML)")
    p.add_argument("-o", "--output", required=True, help="output folder")
    p.add_argument("--goal", nargs="+", metavar="ID", help="blocks to remove (default: every movable block)")
    _add_model_options(p)
    _add_together(p)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("plan", help="a safe unloading sequence from a planner")
    p.add_argument("scene", help="scene file (YAML)")
    p.add_argument("--planner", type=_planner_name, help="unified-planning engine (default: fast-downward; fast-downward-opt with --goal)")
    p.add_argument(
        "--goal",
        nargs="+",
        metavar="ID",
        help="extract these blocks, removing only what must go first (default: remove every movable block)",
    )
    p.add_argument(
        "--encoding",
        choices=("grounded", "lifted"),
        default="grounded",
        help="what the planner gets: relscene's grounding (default, fast) or the lifted domain of `export`",
    )
    p.add_argument("--json", action="store_true", help="print the plan JSON document (default: text)")
    p.add_argument("-o", "--output", help="write to this file instead of standard output (default: standard output)")
    _add_model_options(p)
    _add_checks(p)
    p.add_argument(
        "--relations-check",
        action="store_true",
        help="also check each removal by the relations of the scene it leaves: every present neighbour must still "
        "stand in the model with every block gone so far removed (the relations are the scene's as given; default off)",
    )
    _add_together(p)
    p.set_defaults(func=cmd_plan)

    from relscene.batch import BATCH_KEYS

    p = sub.add_parser(
        "batch",
        help="analyse, export and plan many scenes",
        description="Analyse, export and plan many scenes into OUT/<scene>/, resumably; OUT/summary.csv at the end.",
        epilog=f"BATCH.yaml keys: {', '.join(BATCH_KEYS)}. 'scenes' (required) lists scene files or globs; the others "
        "take the values of the plan command's options of the same name (e.g. support_sets: 3, pile_check: true).",
    )
    p.add_argument("batch", help="BATCH.yaml (scene files or globs and shared options) or a folder of *.yaml scenes")
    p.add_argument("-o", "--output", required=True, help="output folder (created if its parent exists)")
    p.add_argument("--jobs", type=_positive_int, help="scenes in parallel (default: all cores)")
    _add_scheduler(p)
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser("generate", help="generate a scene file: a synthetic wall or container load, or a pile simulated in MuJoCo")
    from relscene.wall import MAX_JITTER_SHARE, WALL_TOLERANCE

    pile = PILE_DEFAULTS  # physics.pile.PileConfig's (a test keeps them equal); importing MuJoCo here would slow every command
    p.add_argument(
        "--kind",
        choices=("wall", "pile", "container"),
        default="wall",
        help="wall: cartons stacked in one wall (no physics); container: a floor-loaded container of mixed cartons, stable "
        "by construction; pile: boxes dropped and settled in MuJoCo (default: wall)",
    )
    p.add_argument("--blocks", type=_positive_int, required=True, help="number of blocks")
    p.add_argument("--seed", type=_nonnegative_int, default=0, help="random seed, an integer >= 0; same seed, same scene (default: 0)")
    p.add_argument(
        "--jitter",
        type=_nonnegative_float,
        metavar="M",
        help=f"wall: pose noise in metres, at most {MAX_JITTER_SHARE * WALL_TOLERANCE:g} (a quarter of the contact tolerance; default: 0)",
    )
    p.add_argument(
        "--size",
        type=_positive_float,
        nargs=2,
        metavar=("MIN", "MAX"),
        help=f"pile: box edge lengths (m) (default: {pile.size[0]:g} {pile.size[1]:g}); container: carton edge lengths "
        "(default: the container generator's mix of carton sizes)",
    )
    p.add_argument(
        "--shift",
        type=_nonnegative_float,
        metavar="M",
        help="container: cartons moved in transit by up to M metres and a degree, still at rest (default: 0)",
    )
    p.add_argument(
        "--mass",
        type=_positive_float,
        nargs=2,
        metavar=("MIN", "MAX"),
        help=f"pile: box masses (kg) (default: {pile.mass[0]:g} {pile.mass[1]:g})",
    )
    p.add_argument(
        "--friction",
        type=_positive_float,
        nargs=2,
        metavar=("MIN", "MAX"),
        help=f"pile: friction factor, one drawn per pile (default: {pile.friction[0]:g} {pile.friction[1]:g})",
    )
    p.add_argument(
        "--config", help="pile: YAML file with size, mass, friction, tilt_deg, per_round, tolerance (default: none; options override it)"
    )
    p.add_argument(
        "--noise",
        type=_nonnegative_float,
        nargs=2,
        metavar=("POS_M", "ANGLE_DEG"),
        help="pile: write the pile as perceived, each movable block moved by up to +-POS_M per axis and turned by up to "
        "+-ANGLE_DEG (with its uncertainty and a raised tolerance); the clean pile goes beside it (OUT.clean.yaml); needs -o "
        "(default: none, the clean pile only)",
    )
    p.add_argument("-o", "--output", help="scene file to write (default: standard output)")
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("validate", help="SUPP and plans against MuJoCo physics")
    p.add_argument("scene", help="scene file (YAML)")
    p.add_argument("--plan", action="store_true", help="also replay the planned unloading order (and a top-down one)")
    p.add_argument(
        "--truth",
        metavar="CLEAN.yaml",
        help="judge in this scene's physics (blocks matched by id), e.g. the clean pile (default: the scene itself)",
    )
    _add_uncertain_poses(p)
    _add_profile(p)
    p.add_argument("--model", choices=MODELS, help="relations the replayed plan comes from (default: the profile's; paper)")
    _add_support_sets(p)
    _add_friction_margin(p)
    _add_checks(p)
    _add_together(p)
    p.add_argument("--json", action="store_true", help="print the validation JSON document (default: text)")
    p.add_argument("--mu-max", type=_positive_float, help="friction in the analysis and the simulation (default: the scene's mu_max)")
    p.add_argument("--jobs", type=_positive_int, default=1, help="worker processes for the simulations (default: 1)")
    p.add_argument("-o", "--output", help="write to this file instead of standard output (default: standard output)")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("show", help="a picture of the scene (3-D) or of its relation graph")
    p.add_argument("scene", help="scene file (YAML)")
    p.add_argument("-o", "--output", help="picture file (.png, .svg or .pdf) (default: none; give -o or --html)")
    p.add_argument(
        "--html",
        metavar="PAGE",
        help="write a self-contained HTML page instead (turn the scene around, toggle relations and contacts; "
        "with --plan, a slider over the removals); opens offline (default: none)",
    )
    p.add_argument("--plan", action="store_true", help="number the blocks by unloading order (--html: a slider over the steps)")
    p.add_argument("--graph", action="store_true", help="draw the ACT/SUPP relation graph instead")
    _add_model_options(p)
    _add_checks(p)
    _add_together(p)
    p.set_defaults(func=cmd_show)

    p = sub.add_parser("bench", help="benchmarks: contacts, supp, plan; fig6 and agreement (MuJoCo piles)")
    p.add_argument("what", choices=("contacts", "supp", "plan", "fig6", "agreement", "container"), help="what to measure")
    p.add_argument("--quick", action="store_true", help=f"fig6: a short preset (N = 5..20, 2 configurations; {FIG6_QUICK_TAKES})")
    p.add_argument(
        "--noise",
        action="store_true",
        help="agreement: rows for piles perceived +-1 mm/0.3 deg and +-3 mm/0.7 deg, every model and P(SUPP) (default: off)",
    )
    p.add_argument(
        "--samples",
        type=_nonnegative_int,
        default=POSE_DEFAULTS.samples,
        metavar="N",
        help=f"agreement --noise: pose samples for P(SUPP) (default {POSE_DEFAULTS.samples}; 0: none)",
    )
    p.add_argument("--configs", type=_positive_int, help="fig6: configurations per N (default 20); agreement: piles (default 100)")
    p.add_argument(
        "--sizes",
        type=_positive_int,
        nargs="+",
        help="scene sizes in blocks (default: contacts, plan 100 500 2000; supp 20 50 100 200; fig6 5 10 ... 100)",
    )
    p.add_argument(
        "--repeats",
        type=_positive_int,
        default=5,
        help="contacts: timed repetitions per size, the best is kept; container: analyses per size, the median kept (default: 5)",
    )
    p.add_argument(
        "--min-seconds",
        type=_nonnegative_float,
        default=1.0,
        help="container: analyse each size again, past --repeats, until its analyses took this many CPU seconds (default 1)",
    )
    p.add_argument("--seed", type=int, default=0, help="agreement: seed of the first pile (default 0; pile i has seed + i)")
    p.add_argument("--jobs", type=_positive_int, help="worker processes (default: all cores; fig6 and agreement: 1)")
    p.add_argument(
        "--support-sets",
        type=_positive_int,
        default=1,
        metavar="K",
        help="supp, plan: also find (and plan with) support sets of up to K (default: 1)",
    )
    p.add_argument(
        "--plans",
        type=_plan_variant,
        nargs="+",
        metavar="LABEL",
        help="agreement: the plans to replay, as model[-setsK][-marginM][-pilecheck][-physicscheck][-togetherK] "
        "(default: paper, elastic, elastic-sets3, elastic-sets3-margin0.3, elastic-sets3-margin0.3-pilecheck)",
    )
    p.add_argument("-o", "--output", help="output file; fig6 and agreement: output folder (default: standard output; fig6, agreement)")
    # bench container (issue 20): whole containers analysed, stage by stage
    p.add_argument("--shift", type=float, default=0.0, metavar="M", help="container: transit shift of the cartons (m; default 0)")
    p.add_argument(
        "--size",
        type=_positive_float,
        nargs=2,
        metavar=("MIN", "MAX"),
        help="container: carton edge lengths (m; default: the generator's mixed sizes)",
    )
    p.add_argument("--with-plan", action="store_true", help="container: also time plan_of (planner and validation)")
    _add_scheduler(p, "fig6, agreement: ")
    p.set_defaults(func=cmd_bench)
    return parser


def exit_on_sigterm():
    """Turn SIGTERM (kill, timeout(1), a cell's supervisor) into SystemExit(143), so that cleanup runs: the planner's
    processes are killed and temporary files removed (pddl.fastdownward._run). Only from the main thread; returns the
    handler it replaced (None where it installed nothing)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))


def main(argv=None) -> int:
    before = exit_on_sigterm()
    try:
        return _main(argv)
    finally:
        if before is not None:
            signal.signal(signal.SIGTERM, before)


def _main(argv=None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # named by the command they were given to, not by the top-level parser
        _refuse(args, f"unrecognized arguments: {' '.join(extra)}{_did_you_mean(parser, args.command, extra)}")
    for dest, option in (("output", "-o/--output"), ("truth", "--truth")):
        if getattr(args, dest, None) == "":  # '' is no path: analyze wrote to stdout, export said ": No such file"
            _refuse(args, f"argument {option}: expected a path, got ''")
    from relscene.progress import stage

    try:
        with stage(args.command, sys.stderr.isatty()):  # one bar for the whole command; its stages name their parts in it
            return args.func(args)
    except PlannerError as exc:
        print(f"relscene: {exc}", file=sys.stderr)
        return 1
    except RelsceneError as exc:
        print(f"relscene: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
