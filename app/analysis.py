"""The analysis pipeline: scene -> CPSN -> ACT -> SUPP, with stage timings."""

from __future__ import annotations

import contextlib
import functools
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from functools import cached_property

from relscene.collector import paused
from relscene.profiles import Settings, resolve
from relscene.progress import bar, stage
from relscene.relations.act import act_relations
from relscene.relations.contacts import Contact
from relscene.relations.cpsn import contact_network
from relscene.relations.scene import Scene
from relscene.solvers.carried import carried_load
from relscene.solvers.problem import target_problems
from relscene.solvers.supp import SuppResult, decide_supp, decide_supp_scenes, default_jobs


@dataclass(frozen=True, eq=False)
class Analysis:
    scene: Scene
    contacts: tuple[Contact, ...]
    act: tuple[tuple[str, str], ...]
    supp: SuppResult | None
    model: str
    mu_max: float
    timing: dict = field(default_factory=dict)
    support_sets: int = 1  # largest support set looked for (1: pairwise SUPP only)
    friction_margin: float = 0.0  # share of mu_max held in reserve: SUPP is decided with mu_supp
    profile: str = "paper"  # the profile the settings came from (relscene.profiles); explicit settings override it
    settings: Settings = field(default_factory=Settings)  # every setting, the removal checks for plan_of among them
    preload: str = "none"  # the elastic model's pre-load as used: "overlap", "equilibrium" or "none" (preload_mode)
    supp_probability: tuple = ()  # (supporter, target, p) from pose samples (relscene.sampling); () when not sampled
    supp_threshold: float | None = None  # supp holds the pairs with p >= this, when sampled
    sampling: dict = field(default_factory=dict)  # samples, redraws, undecided (sample, pair) left out of p, seed
    refine_poses: float | None = None  # the contact tolerance after the camera's poses were refined (relations.refine)

    @property
    def mu_supp(self) -> float:
        """The friction factor the equilibrium programs were given: (1 - friction_margin) * mu_max."""
        return self.mu_max * (1.0 - self.friction_margin)

    @cached_property
    def obstructs(self) -> dict[str, tuple[tuple[str, str], ...]]:
        """Corridor -> OBSTRUCTS(Y, X) pairs of the scene (relations.corridors), computed once per analysis."""
        from relscene.relations.corridors import all_obstructs

        return all_obstructs(self.scene)


PRELOADS = ("auto", "overlap", "equilibrium", "none")


@dataclass(frozen=True)
class PoseOptions:
    """The options for poses from a camera (docs/perception.md), with the defaults of ``relscene analyze``, ``plan``,
    Session and batch files (analyze() itself samples only when asked: its samples default to 0)."""

    preload: str = "auto"
    samples: int = 32
    sample_seed: int = 0
    supp_threshold: float = 0.25
    elastic_solver: str = "batch"
    refine_poses: float | None = None  # a contact tolerance (m): the camera's poses closed onto their contacts first


POSE_DEFAULTS = PoseOptions()


def pose_option_problem(preload, samples, sample_seed, supp_threshold, elastic_solver, refine_poses=None) -> tuple[str, str] | None:
    """(key, what is wrong) of the first bad camera option, or None: what the CLI's arguments refuse, in the words
    analyze, Session and batch files report it with."""
    from relscene.solvers.supp import ELASTIC_SOLVERS

    if preload not in PRELOADS:
        return "preload", f"expected one of {', '.join(PRELOADS)}, got {preload!r}"
    if elastic_solver not in ELASTIC_SOLVERS:
        return "elastic_solver", f"expected one of {', '.join(ELASTIC_SOLVERS)}, got {elastic_solver!r}"
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 0:
        return "samples", f"expected a whole number >= 0, got {samples!r}"
    if isinstance(sample_seed, bool) or not isinstance(sample_seed, int) or sample_seed < 0:  # numpy's seeds are >= 0
        return "sample_seed", f"expected a whole number >= 0, got {sample_seed!r}"
    if isinstance(supp_threshold, bool) or not isinstance(supp_threshold, (int, float)) or not 0 < supp_threshold <= 1:
        return "supp_threshold", f"expected a number in (0, 1], got {supp_threshold!r}"
    if refine_poses is not None:
        from relscene.relations.units import MAX_TOLERANCE_M

        number = not isinstance(refine_poses, bool) and isinstance(refine_poses, (int, float))
        if not number or not 0 < refine_poses <= MAX_TOLERANCE_M:
            return "refine_poses", f"expected a contact tolerance in metres, in (0, {MAX_TOLERANCE_M:g}], got {refine_poses!r}"
    return None


def pose_values(preload, samples, sample_seed, supp_threshold, elastic_solver, refine_poses=None) -> dict:
    """Checked camera options (pose_option_problem) as analyze takes them, by name, the numbers as floats."""
    return {
        "preload": preload,
        "samples": samples,
        "sample_seed": sample_seed,
        "supp_threshold": float(supp_threshold),
        "elastic_solver": elastic_solver,
        "refine_poses": None if refine_poses is None else float(refine_poses),
    }


def check_options(
    preload: str, samples: int, sample_seed: int, supp_threshold: float, elastic_solver: str, mu_max=None, jobs=None, refine_poses=None
) -> None:
    """ValueError naming the option, for a bad pre-load, sample count or seed, threshold, elastic solver, friction factor
    or worker count (analyze and Session: what the CLI's arguments refuse)."""
    if mu_max is not None and (isinstance(mu_max, bool) or not isinstance(mu_max, (int, float)) or not 0 < mu_max < float("inf")):
        raise ValueError(f"mu_max: expected a positive number, got {mu_max!r}")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ValueError(f"jobs: expected a positive integer, got {jobs!r}")
    problem = pose_option_problem(preload, samples, sample_seed, supp_threshold, elastic_solver, refine_poses)
    if problem is not None:
        raise ValueError(": ".join(problem))


def model_preload(model: str, scene: Scene, preload: str = "auto") -> str:
    """The pre-load a model decides the scene with: the elastic model's (preload_mode), "none" in the other models."""
    return preload_mode(scene, preload) if model == "elastic" else "none"


def preload_mode(scene: Scene, preload: str = "auto") -> str:
    """The elastic model's pre-load for a scene: "auto" reads it from the scene (solvers.elastic, "Pre-load").

    A scene whose poses are exact (``compliance``, no ``uncertainty``:
    simulator output) keeps the overlap pre-load; a scene with ``uncertainty``
    (poses from a camera) gets the pile's equilibrium; a scene with neither
    (hand-written) none.
    """
    if preload != "auto":
        return preload
    if scene.uncertain:
        return "equilibrium"
    return "overlap" if scene.compliance else "none"


@paused()  # relscene.collector: the collector's scans grew faster than the scene
def analyze(
    scene: Scene,
    *,
    profile: str | None = None,
    model: str | None = None,
    mu_max: float | None = None,
    jobs: int | None = None,
    supp: bool = True,
    support_sets: int | None = None,
    friction_margin: float | None = None,
    pile_check: bool | None = None,
    physics_check: bool | None = None,
    progress: bool = False,
    preload: str = "auto",
    samples: int = 0,
    sample_seed: int = 0,
    supp_threshold: float = 0.25,
    elastic_solver: str = "batch",
    refine_poses: float | None = None,
) -> Analysis:
    """Contacts, ACT and (supp=True) SUPP relations of a scene.

    profile (relscene.profiles; default 'paper') gives every setting left
    None. mu_max overrides the scene's maximal friction factor; support_sets
    >= 2 also finds minimal support sets of up to that many neighbours
    (solvers.supp). friction_margin in [0, 1) decides SUPP with only (1 -
    friction_margin) * mu_max: a block then counts as staying only if it would
    stay with that share of its friction gone (a design margin; see
    docs/method.md). pile_check and physics_check are kept for plan_of.
    progress: bars on stderr (relscene.progress): the stages by name, the SUPP
    targets, the pose samples.
    preload: the elastic model's pre-load, one of PRELOADS (preload_mode).
    samples > 0 on a scene with ``uncertainty``: P(SUPP) from that many pose
    samples (relscene.sampling, seeded with sample_seed), and SUPP is the
    pairs with p >= supp_threshold (support sets stay the observed scene's).
    elastic_solver: solvers.supp.ELASTIC_SOLVERS, how the elastic model is solved.
    refine_poses: a contact tolerance (m): a scene with ``uncertainty`` has its
    poses moved to close their contacts first (relations.refine), and is then
    analysed at that tolerance; so is each pose sample, drawn around the poses
    as observed. A sample that is no static configuration at that tolerance
    decides nothing (relscene.sampling). Without uncertainty: no effect.
    """
    check_options(preload, samples, sample_seed, supp_threshold, elastic_solver, mu_max, jobs, refine_poses)
    settings = resolve(
        profile,
        model=model,
        support_sets=support_sets,
        friction_margin=friction_margin,
        pile_check=pile_check,
        physics_check=physics_check,
    )
    model, support_sets, friction_margin = settings.model, settings.support_sets, settings.friction_margin
    mu = scene.mu_max if mu_max is None else float(mu_max)
    timing = {}
    observed = scene  # the poses as given: the samples are drawn around them
    refine = refine_poses if refine_poses is not None and scene.uncertain else None
    with stage("contacts, ACT", progress):
        t0 = time.perf_counter()
        contacts = contact_network(scene)
        if refine is not None:
            from relscene.relations.refine import refined_scene

            scene, contacts = refined_scene(scene, contacts, refine)
        t1 = time.perf_counter()
        act = act_relations(contacts, scene.tolerances)
        t2 = time.perf_counter()
    timing["contacts_s"] = t1 - t0
    timing["act_s"] = t2 - t1
    result = None
    mode = model_preload(model, scene, preload)
    mu_supp = mu * (1.0 - friction_margin)
    extra = {}
    if supp:
        result = _supp(scene, contacts, act, model, mode, mu_supp, jobs, support_sets, progress, elastic_solver)
        timing["supp_s"] = time.perf_counter() - t2
        if samples and scene.uncertain:
            from relscene.sampling import supp_probability, thresholded

            with stage("pile equilibrium", progress and mode == "equilibrium" and SAMPLE_LOAD == "carried"):
                observed_load = _pile_load(scene, contacts, mode, mu_supp) if SAMPLE_LOAD == "carried" else None
            t3 = time.perf_counter()
            outcomes = _sample_outcomes(
                observed, samples, sample_seed, model, mode, mu_supp, elastic_solver, contacts, observed_load, jobs, progress, refine
            )
            prob, cost = supp_probability(result, outcomes, samples)
            timing["sampling_s"] = time.perf_counter() - t3
            chosen = set(thresholded(prob, supp_threshold))
            result = replace(result, supp=tuple(p for p in ((z, x) for z, x, _ in prob) if p in chosen))
            extra = {"supp_probability": prob, "supp_threshold": float(supp_threshold), "sampling": {**cost, "seed": sample_seed}}
    return Analysis(
        scene,
        contacts,
        act,
        result,
        model,
        mu,
        timing,
        support_sets,
        float(friction_margin),
        profile or "paper",
        settings,
        preload=mode,
        refine_poses=refine,
        **extra,
    )


def _sample_outcomes(scene, samples, seed, model, mode, mu_supp, elastic_solver, contacts, observed_load, jobs, progress, refine=None):
    """Every pose sample's outcome (relscene.sampling.outcome), in sample order.

    The elastic model's batch solver decides all samples in one solve (their
    problems held at once); every other model decides one sample at a time, so
    only one sample's problems are alive, in jobs worker processes (default:
    every core) when more than one, each drawing its samples itself from their
    seeds. The outcomes do not depend on which process decided a sample.
    """
    # the observed contacts go along only with a load to carry over (which keeps the samples in this process)
    carried = None if observed_load is None else contacts
    drawn = functools.partial(_sample_problems, scene, seed, mode, mu_supp, carried, observed_load, refine)
    if model == "elastic" and elastic_solver == "batch":
        sets, redraws = [], []
        with bar(samples, "samples: contacts", "sample", progress) as b:
            for k in range(samples):
                problems, r = drawn(k)
                sets.append(problems)
                redraws.append(r)
                b.update(1)
        with stage(f"samples: SUPP of {samples}", progress):
            results = decide_supp_scenes([p or () for p in sets], model, mu_supp, 1, elastic_solver)
        return [_outcome_of(p, res, r, scene) for p, res, r in zip(sets, results, redraws, strict=True)]
    decide = functools.partial(_sample_outcome, drawn, model, mu_supp, elastic_solver, scene)
    jobs = min(samples, default_jobs() if jobs is None else jobs)
    here = observed_load is not None or jobs <= 1  # the observed pile's load stays in this process
    out = []
    with bar(samples, "samples", "sample", progress) as b, contextlib.nullcontext() if here else ProcessPoolExecutor(jobs) as pool:
        for o in (map if here else pool.map)(decide, range(samples)):
            out.append(o)
            b.update(1)
    return out


def _sample_problems(scene, seed, mode, mu_supp, contacts, observed_load, refine, k):
    """Pose sample k drawn (relscene.sampling.draw_sample) and its target problems: (problems, blocks drawn again).

    observed_load: the observed scene's pile load to carry over to the sample (with contacts, the observed scene's), or None.
    refine: the contact tolerance of analyze's refine_poses, or None; the sample is refined as the observed scene is,
    and where it is no static configuration at that tolerance, problems is None (the sample decides nothing).
    """
    from relscene.relations.errors import SceneError
    from relscene.sampling import draw_sample

    s, cs, redraws = draw_sample(scene, k, seed)
    if refine is not None:
        from relscene.relations.refine import refined_scene

        try:
            s, cs = refined_scene(s, cs, refine)
        except SceneError:
            return None, redraws
    load = None if observed_load is None else carried_load(observed_load, contacts, cs)
    return _problems(s, cs, act_relations(cs, s.tolerances), mode, mu_supp, load), redraws


def _outcome_of(problems, result, redraws, scene):
    """relscene.sampling.outcome of a sample, or, for one with no problems (None: not static once refined), a sample
    that balances no block of the scene: it says nothing of any pair."""
    from relscene.sampling import outcome

    if problems is None:
        return (), (), redraws, ((), tuple(scene.movable_ids))
    return outcome(result, redraws)


def _sample_outcome(drawn, model, mu_supp, elastic_solver, scene, k):
    """One pose sample drawn (drawn(k): _sample_problems) and decided, a worker's task: relscene.sampling.outcome."""
    problems, redraws = drawn(k)
    result = None if problems is None else decide_supp(problems, model, mu_supp, 1, 1, elastic_solver)
    return _outcome_of(problems, result, redraws, scene)


def _supp(
    scene, contacts, act, model, mode, mu_supp, jobs, support_sets, progress: bool = False, elastic_solver: str = "batch"
) -> SuppResult:
    """SUPP of one scene in a model with a pre-load mode (the pile's equilibrium solved first where asked)."""
    with stage("pile equilibrium", progress and mode == "equilibrium"):
        load = _pile_load(scene, contacts, mode, mu_supp)
    problems = _problems(scene, contacts, act, mode, mu_supp, load)
    if progress:
        return _decide_with_bar(problems, model, mu_supp, jobs, support_sets, elastic_solver)
    return decide_supp(problems, model, mu_supp, jobs, support_sets, elastic_solver)


def _pile_load(scene, contacts, mode, mu_supp):
    """The pile's equilibrium load (solvers.assembly.pile_load) where mode asks for it, else None."""
    if mode != "equilibrium":
        return None
    from relscene.solvers.assembly import pile_load

    return pile_load(scene, contacts, mu_supp)


# Pose samples with the equilibrium pre-load: "carried" takes the observed scene's pile load over to each sample
# (solvers.carried), "own" solves each sample's (docs/perception.md compares them).
SAMPLE_LOAD = "carried"


def _problems(scene, contacts, act, mode, mu_supp, load=None):
    """The scene's target problems with the pre-load of mode (the pile's equilibrium solved first where asked, unless given)."""
    if load is None:
        load = _pile_load(scene, contacts, mode, mu_supp)
    return target_problems(scene, contacts, act, mode, load)


def merge_supp(results) -> SuppResult:
    """One SuppResult of several over disjoint targets, ordered as solvers.supp.decide_supp orders its own."""
    from relscene.relations.scene import id_key

    results = list(results)
    decisions = sorted((d for r in results for d in r.decisions), key=lambda d: (id_key(d.supporter), id_key(d.target)))
    inconsistent = tuple(sorted((t for r in results for t in r.inconsistent), key=lambda t: id_key(t[0])))
    sets = tuple(sorted((s for r in results for s in r.sets), key=lambda t: ([id_key(z) for z in t[0]], id_key(t[1]))))
    supp = tuple((d.supporter, d.target) for d in decisions if d.supp)
    marginal = tuple((d.supporter, d.target) for d in decisions if d.marginal)  # the planner counts them as supports
    return SuppResult(
        supp,
        inconsistent,
        tuple(decisions),
        sum(r.ipopt_solves for r in results),
        sets,
        marginal,
        sum(r.solves for r in results),
        sum(r.geometry for r in results),
    )


def _decide_with_bar(problems, model: str, mu_supp: float, jobs, support_sets: int, elastic_solver: str = "batch") -> SuppResult:
    """decide_supp in about 20 parts, with a bar over the targets decided (each target is decided on its own)."""
    from relscene.solvers.supp import default_jobs

    problems = list(problems)
    workers = default_jobs() if jobs is None else max(1, int(jobs))
    size = max(8 * workers, -(-len(problems) // 20), 1)
    parts = []
    with bar(len(problems), "SUPP", "target", enabled=True) as b:
        for i in range(0, len(problems), size):
            chunk = problems[i : i + size]
            parts.append(decide_supp(chunk, model, mu_supp, jobs, support_sets, elastic_solver))
            b.update(len(chunk))
    return merge_supp(parts)
