"""The coupling plan: what a master does at each communication step, as typed data.

The master keeps every signal in one float64 buffer.  The plan, built from the
orchestration and the FMUs' model descriptions alone (no FMU is instantiated),
says

* where each signal lives (:class:`SignalTable`: per instance its outputs in
  reading order, then its driven inputs in setting order, then the rest; then
  the master's own signals, the external inputs and the torn inputs);
* what the evaluation at a communication point does (:class:`EvalOp`, grouped
  into :class:`EvalBatch` es whose inputs are gathered in one go);
* what each instance's step takes (:class:`StepOp`): its driven inputs, where
  in the step each is used (θ), and under Gauss-Seidel the fresh state outputs
  of instances stepped before it.

The master binds the plan to live FMUs (ctypes arrays over the buffer) and runs it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cosim.coupling import graph as _graph
from cosim.coupling import energy as _energy
from cosim.coupling import impedance as _imp
from cosim.errors import CosimError, shown
from cosim.patterns import matches, near

SIGNAL_TYPES = ("Real", "Integer", "Enumeration", "Boolean")  # what connections carry (String: parameters)
MASTER_SIGNALS = ("master.loop_residual", "master.iterations", "master.h", "master.step_error")


FORCE_UNITS = ("N", "N.m", "Nm", "N*m", "kN", "kN.m")


def theta(name: str, unit: str | None = None) -> float:
    """Where in a step an input is used: forces and moments (port ``.F``/``.M`` or any input in
    N or N·m, such as a body's ``F_ext``) at mid-step, the rest at its end."""
    return 0.5 if name.rsplit(".", 1)[-1] in ("F", "M") or unit in FORCE_UNITS else 1.0


def _unit(orch, full: str) -> str | None:
    inst, _, var = full.partition(".")
    v = orch.fmus[inst].variables.get(var) if inst in orch.fmus else None
    return v.unit if v is not None else None


@dataclass(frozen=True)
class Region:
    """One instance's slots: outputs [start, driven), driven inputs [driven, undriven),
    inputs nothing drives [undriven, end)."""

    start: int
    driven: int
    undriven: int
    end: int


@dataclass
class SignalTable:
    """Where every signal lives in the master's buffer."""

    slot: dict[str, int]  # "instance.variable" → buffer index
    regions: dict[str, Region]
    variables: dict[str, list[str]]  # instance → its variable names in slot order
    n_signals: int  # instance signals occupy [0, n_signals)
    residual: int  # master.loop_residual
    iterations: int  # master.iterations
    external0: int  # first external (track, source) input value
    tear0: int  # first torn-input value
    size: int
    master: list[str] = field(default_factory=lambda: list(MASTER_SIGNALS))  # in [n_signals, external0)

    @property
    def step(self) -> int:
        """master.h: the step that ended at the point [s]."""
        return self.n_signals + 2

    @property
    def step_error(self) -> int:
        """master.step_error: the step's estimated coupling error over the tolerance (0: not estimated)."""
        return self.n_signals + 3

    def name_of(self, index: int) -> str:
        return next(n for n, s in self.slot.items() if s == index)

    @property
    def energy0(self) -> int:
        """First coupling-energy signal (after the master's own signals)."""
        return self.n_signals + len(MASTER_SIGNALS)


@dataclass
class EvalOp:
    """Set ``inputs`` of ``instance`` (slots from ``input_slot`` on), then get ``outputs`` (slots
    from ``output_slot`` on)."""

    instance: str
    inputs: list[str]
    input_slot: int
    outputs: list[str]
    output_slot: int
    sources: list[int]  # buffer slot each input is gathered from (its first source)
    slow: int = 0  # the last ``slow`` inputs are a body's impedance inputs: set only when they change

    @property
    def input_slots(self) -> range:
        return range(self.input_slot, self.input_slot + len(self.inputs))

    @property
    def output_slots(self) -> range:
        return range(self.output_slot, self.output_slot + len(self.outputs))


@dataclass
class EvalBatch:
    """Evaluation ops whose inputs are gathered in one go: ``buf[dst] = buf[src]``, then the
    further sources of sum connections added (``buf[sum_dst] += buf[sum_src]``), then the ops."""

    dst: np.ndarray
    src: np.ndarray
    sum_dst: np.ndarray | None
    sum_src: np.ndarray | None
    ops: list[int]  # indices into Plan.eval_ops
    prod_dst: np.ndarray | None = None  # impedance: buf[prod_dst] += buf[prod_b] · buf[prod_a]
    prod_b: np.ndarray | None = None
    prod_a: np.ndarray | None = None


@dataclass
class Fresh:
    """Gauss-Seidel: ``xin[pos] = buf[slot]`` before a step, a state output of an instance already stepped."""

    pos: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    slot: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    def __bool__(self) -> bool:
        return bool(len(self.pos))


@dataclass
class StepOp:
    """One instance's step: its driven inputs are ``xin[start:stop]``, those that change over the step
    first (``xin[start:changing]``; the held ones keep what the evaluation set); Gauss-Seidel's fresh values."""

    instance: str
    inputs: list[str]
    start: int
    stop: int
    changing: int = 0
    fresh_end: Fresh = field(default_factory=Fresh)  # used at the step's end: the value itself
    fresh_mid: Fresh = field(default_factory=Fresh)  # used at mid-step: averaged with the value at t_n
    prelim: list[str] = field(default_factory=list)  # state outputs read right after the step
    prelim_slot: int = 0


@dataclass
class Plan:
    table: SignalTable
    schedule: _graph.Schedule
    eval_ops: list[EvalOp]
    init: list[EvalBatch]  # the evaluation at the start time: every op
    after_step: list[EvalBatch]  # after a step: without ops whose outputs Gauss-Seidel already read
    steps: list[StepOp]  # in stepping order
    in_slots: np.ndarray  # buffer slot of every driven input, instance by instance (xin's layout)
    theta: np.ndarray  # per driven input: where in the step it is used
    held: set[str]  # driven inputs held over the step (discrete)
    external_pos: np.ndarray  # xin positions of the external inputs
    tear_src: list[list[int]]  # per torn input: the slots its sources sum
    start_values: dict[int, float]  # input slot → value before the first evaluation
    logged: list[str] = field(default_factory=list)
    impedance: "_imp.ImpedancePlan | None" = None  # impedance coupling, when on
    energy: "_energy.EnergySpec | None" = None  # the coupling energy monitor's connections


# -- building ------------------------------------------------------------------------------

@dataclass
class _Interface:
    """The connectable variables of each instance and what drives each input."""

    inputs: dict[str, list[str]]
    outputs: dict[str, list[str]]
    depends: dict[str, dict[str, list[str]]]
    sources: dict[str, list[str]]  # "i.input" → ["j.output", …]
    connections: list  # the connections the run couples (impedance ones only with impedance coupling)


def _couples(orch, c) -> bool:
    """A connection into a body's impedance input couples only under impedance coupling."""
    return orch.impedance or not _imp.body_force(orch, c.target)


def _interface(orch, logging: bool = True) -> _Interface:
    names = list(orch.instances)
    real = {i: {n: v for n, v in orch.fmus[i].variables.items() if v.type in SIGNAL_TYPES} for i in names}
    inputs = {i: [n for n, v in real[i].items() if v.causality == "input"] for i in names}
    outputs = {i: [n for n, v in real[i].items() if v.causality == "output"] for i in names}
    depends = {i: {o: [d for d in (real[i][o].depends_on or []) if d in inputs[i]] for o in outputs[i]}
               for i in names}
    for c in orch.connections:
        for s in [c.target, *c.sources]:
            i, var = s.split(".", 1)
            if var not in real[i]:
                kind = orch.fmus[i].variables[var].fmi_type or orch.fmus[i].variables[var].type
                raise CosimError(f"{orch.path}: {c.where}: {s!r} is a {kind} variable; {kind} "
                                 f"variables cannot be connected (String: give it as a parameter)")
    conns = [c for c in orch.connections if _couples(orch, c)]
    # an output nothing reads and the log leaves out is never fetched from its FMU
    used = {s for c in conns for s in c.sources}
    outputs = {i: [o for o in outs if f"{i}.{o}" in used or (logging and orch.logged(f"{i}.{o}"))]
               for i, outs in outputs.items()}
    depends = {i: {o: depends[i][o] for o in outputs[i]} for i in names}
    return _Interface(inputs, outputs, depends, {c.target: c.sources for c in conns}, conns)


def _table(orch, sched: _graph.Schedule, iface: _Interface, driven, n_external: int,
           master: list[str]) -> SignalTable:
    """Slots: per instance outputs in reading order, driven inputs in setting order, the rest."""
    names = list(orch.instances)
    out_order = {i: [] for i in names}
    in_order = {i: [] for i in names}
    for op in sched.ops:
        out_order[op.instance] += op.get_outputs
        in_order[op.instance] += _op_inputs(orch, op, driven)[0]
    slot, regions, variables, off = {}, {}, {}, 0
    for i in names:
        undriven = [x for x in iface.inputs[i] if x not in in_order[i]]
        variables[i] = out_order[i] + in_order[i] + undriven
        start, n_out, n_in = off, len(out_order[i]), len(in_order[i])
        for n in variables[i]:
            slot[f"{i}.{n}"] = off
            off += 1
        regions[i] = Region(start, start + n_out, start + n_out + n_in, off)
    n, nm = off, len(master)
    return SignalTable(slot, regions, variables, n, n, n + 1, n + nm, n + nm + n_external,
                       n + nm + n_external + len(sched.torn), list(master))


def _start_values(orch, table: SignalTable) -> dict[int, float]:
    """Inputs before the first evaluation: the orchestration's value for an undriven input, else the start."""
    values = {}
    for i, reg in table.regions.items():
        given = orch.scalar_parameters(i)
        for n in table.variables[i][reg.driven - reg.start:]:
            value = given.get(n, orch.fmus[i].variables[n].start)
            if value is not None:
                values[table.slot[f"{i}.{n}"]] = float(value)  # Boolean: True -> 1.0
    return values


def _op_inputs(orch, op, driven) -> tuple[list[str], int]:
    """The driven inputs an evaluation op sets, a body's impedance inputs last, and how many those are
    (they change when an element's operating point does, not every step: set only when they change)."""
    ins = [x for x in op.set_inputs if driven(f"{op.instance}.{x}")]
    slow = [x for x in ins if _imp.body_force(orch, f"{op.instance}.{x}")]
    return [x for x in ins if x not in slow] + slow, len(slow)


def _eval_ops(orch, sched: _graph.Schedule, table: SignalTable, driven, src: dict[int, int]) -> list[EvalOp]:
    in_cur = {i: r.driven for i, r in table.regions.items()}
    out_cur = {i: r.start for i, r in table.regions.items()}
    ops = []
    for op in sched.ops:
        ins, slow = _op_inputs(orch, op, driven)
        a, c = in_cur[op.instance], out_cur[op.instance]
        in_cur[op.instance] += len(ins)
        out_cur[op.instance] += len(op.get_outputs)
        ops.append(EvalOp(op.instance, ins, a, list(op.get_outputs), c, [src[d] for d in range(a, a + len(ins))],
                          slow))
    return ops


def _batches(ops: list[EvalOp], skip: set[int], sums: list[tuple[int, int]],
             prods: list[tuple[int, int, int]] = ()) -> list[EvalBatch]:
    """Group evaluation ops: a batch starts where an op reads what the current batch writes."""
    groups: list[list[int]] = []
    reads: set[int] = set()
    extra: dict[int, list[int]] = {}
    for d, s in sums:
        extra.setdefault(d, []).append(s)
    for d, b, _ in prods:
        extra.setdefault(d, []).append(b)
    for k, op in enumerate(ops):
        if k in skip:
            continue
        needs = set(op.sources) | {s for d in op.input_slots for s in extra.get(d, ())}
        if not groups or needs & reads:
            groups.append([])
            reads = set()
        groups[-1].append(k)
        reads |= set(op.output_slots)
    out = []
    for g in groups:
        dst = [d for k in g for d in ops[k].input_slots]
        src = [s for k in g for s in ops[k].sources]
        dset = set(dst)
        sd = [(d, s) for d, s in sums if d in dset]
        pd = [x for x in prods if x[0] in dset]
        arr = lambda rows, k: np.array([r[k] for r in rows], int) if rows else None  # noqa: E731
        out.append(EvalBatch(np.array(dst, int), np.array(src, int), arr(sd, 0), arr(sd, 1), g,
                             arr(pd, 0), arr(pd, 1), arr(pd, 2)))
    return out


def _discrete(orch, full: str, sources: dict) -> bool:
    """An input that is not Real, or is fed by a discrete or non-Real output: it changes only at
    events, so extrapolating it would invent values between them."""
    for s in [full, *sources.get(full, [])]:
        i, n = s.split(".", 1)
        v = orch.fmus[i].variables[n]
        if v.type != "Real" or v.variability == "discrete":
            return True
    return False


def _gauss_seidel(orch, sched, table, iface, steps: dict[str, StepOp], theta_of: np.ndarray,
                  eval_ops: list[EvalOp]) -> set[int]:
    """Fresh state outputs for instances stepped later, and the evaluation ops this makes redundant."""
    slot, in_pos = table.slot, {}
    pos = 0
    for i in orch.instances:
        for n in steps[i].inputs:
            in_pos[f"{i}.{n}"] = pos
            pos += 1
    stepped: set[str] = set()
    ends: dict[str, list[tuple[int, int, str]]] = {}
    order = sched.gs_order
    for i in order:
        fresh = []
        for n in steps[i].inputs:
            srcs = iface.sources.get(f"{i}.{n}", [])
            if len(srcs) == 1:
                j, var = srcs[0].split(".", 1)
                if j in stepped and var in sched.state_outputs[j]:
                    fresh.append((in_pos[f"{i}.{n}"], slot[srcs[0]], j))
        ends[i] = [f for f in fresh if theta_of[f[0]] == 1.0]
        mid = [f for f in fresh if 0.0 < theta_of[f[0]] < 1.0]
        steps[i].fresh_mid = Fresh(np.array([f[0] for f in mid], int), np.array([f[1] for f in mid], int))
        stepped.add(i)
    # one gather serves every later instance whose fresh sources have already stepped
    for k, i in enumerate(order):
        merged = list(ends[i])
        if merged:
            before = set(order[:k])
            for j in order[k + 1:]:
                merged += [f for f in ends[j] if f[2] in before]
                ends[j] = [f for f in ends[j] if f[2] not in before]
        steps[i].fresh_end = Fresh(np.array([f[0] for f in merged], int), np.array([f[1] for f in merged], int))
    return _prelims(iface, sched, steps, eval_ops)


def _prelims(iface, sched, steps: dict[str, StepOp], eval_ops: list[EvalOp]) -> set[int]:
    """State outputs that later instances take fresh, read right after each step (the shortest
    prefix of the instance's first read that holds them); evaluation ops left with nothing to do."""
    fresh = {int(s) for op in steps.values() for f in (op.fresh_end, op.fresh_mid) for s in f.slot}
    skip = set()
    for i in sched.gs_order:
        first = next((k for k, e in enumerate(eval_ops) if e.instance == i and e.outputs), None)
        if first is None:
            continue
        e = eval_ops[first]
        state = [o for o in e.outputs if o in sched.state_outputs[i]]
        assert e.outputs[:len(state)] == state  # the schedule puts state outputs first
        needed = [k for k, s in enumerate(e.output_slots[:len(state)]) if s in fresh]
        if needed:
            prelim = state[:needed[-1] + 1]
            steps[i].prelim, steps[i].prelim_slot = prelim, e.output_slot
            first_op = next(k for k, x in enumerate(eval_ops) if x.instance == i)
            if not eval_ops[first_op].inputs and len(prelim) == len(eval_ops[first_op].outputs):
                skip.add(first_op)  # state outputs read after the step need no second read
    return skip


def build(orch, external_targets: list[str] = (), logging: bool = True) -> Plan:
    """The plan of ``orch`` (a loaded :class:`cosim.orchestration.Orchestration`); ``external_targets``:
    the inputs fed by the track and the time sources, in the order their values arrive; without
    ``logging`` only the outputs something reads are fetched."""
    iface = _interface(orch, logging)
    names = list(orch.instances)
    imp_spec = _imp.spec(orch, set(iface.sources)) if orch.impedance else None
    graph_sources = dict(iface.sources)
    for target, extra in (imp_spec.extra_sources.items() if imp_spec else ()):
        graph_sources[target] = graph_sources[target] + extra  # read after the element's B output
    sched = _graph.build(names, iface.inputs, iface.outputs, iface.depends, graph_sources)
    if orch.order is not None:
        sched.gs_order = list(orch.order)
    external = set(external_targets)
    driven = lambda full: full in iface.sources or full in external or full in sched.torn  # noqa: E731
    energy = _energy.spec(orch, iface.connections) if orch.energy_monitor \
        else _energy.EnergySpec()
    table = _table(orch, sched, iface, driven, len(external_targets), list(MASTER_SIGNALS) + energy.names)
    slot = table.slot
    src = {slot[c.target]: slot[c.sources[0]] for c in iface.connections}
    sums = [(slot[c.target], slot[s]) for c in iface.connections for s in c.sources[1:]]
    src.update({slot[t]: table.external0 + k for k, t in enumerate(external_targets)})
    src.update({slot[t]: table.tear0 + k for k, t in enumerate(sched.torn)})
    eval_ops = _eval_ops(orch, sched, table, driven, src)
    held = {f"{i}.{n}" for i, reg in table.regions.items()
            for n in table.variables[i][reg.driven - reg.start:reg.undriven - reg.start]
            if _discrete(orch, f"{i}.{n}", iface.sources) or _imp.body_force(orch, f"{i}.{n}")}
    steps, in_full = _step_ops(table, names, held)
    theta_of = np.array([0.0 if f in held else theta(f, _unit(orch, f)) for f in in_full])  # θ = 0: held
    skip = _gauss_seidel(orch, sched, table, iface, steps, theta_of, eval_ops) if orch.gauss_seidel else set()
    in_pos = {f: k for k, f in enumerate(in_full)}
    impedance = _imp.bind_slots(imp_spec, slot, in_pos) if imp_spec else None
    prods = list(zip(impedance.prod_dst, impedance.prod_b, impedance.prod_a)) if impedance else []
    order = sched.gs_order if orch.gauss_seidel else names
    return Plan(table, sched, eval_ops, _batches(eval_ops, set(), sums, prods),
                _batches(eval_ops, skip, sums, prods), [steps[i] for i in order],
                np.array([slot[f] for f in in_full], int), theta_of, held,
                np.array([in_pos[t] for t in external_targets], int),
                [[slot[s] for s in iface.sources[t]] for t in sched.torn], _start_values(orch, table),
                _logged(orch, table), impedance, energy)


def _step_ops(table: SignalTable, names, held: set[str]) -> tuple[dict[str, StepOp], list[str]]:
    """Each instance's step op over its driven inputs (those held over the step last), and every
    driven input in step-input order."""
    steps, pos, in_full = {}, 0, []
    for i in names:
        reg = table.regions[i]
        ins = table.variables[i][reg.driven - reg.start:reg.undriven - reg.start]
        moving = [n for n in ins if f"{i}.{n}" not in held]
        ins = moving + [n for n in ins if f"{i}.{n}" in held]
        steps[i] = StepOp(i, ins, pos, pos + len(ins), pos + len(moving))
        pos += len(ins)
        in_full += [f"{i}.{n}" for n in ins]
    return steps, in_full


def _logged(orch, table: SignalTable) -> list[str]:
    """The logged signals; a ``log.signals`` pattern that matches no signal is an error naming close ones."""
    every = [f"{i}.{n}" for i in orch.instances for n in table.variables[i]]
    known = every + [f"{i}.{n}" for i in orch.instances for n in orch.fmus[i].variables] + table.master
    for p in orch.log_patterns:  # against every variable: a run without a log reads only what it needs
        if not any(matches(s, p) for s in known):
            raise CosimError(f"{orch.path}: log.signals: {shown(p)} matches no signal" + near(p, every + table.master))
    out = [s for s in every if orch.logged(s)]
    return out + table.master
