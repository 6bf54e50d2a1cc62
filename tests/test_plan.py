"""The coupling plan is typed data built from model descriptions alone (no FMU instantiated)."""
from pathlib import Path

import pytest

from cosim import orchestration
from cosim.coupling import plan as _plan
from cosim.fmi import instance2, instance3

ORCH = Path(__file__).resolve().parents[1] / "orchestrations"
TRACK = ["tyre.road.z.x", "tyre.road.z.v"]


@pytest.fixture
def quarter_car(monkeypatch):
    def refuse(self):
        raise AssertionError("building a plan must not instantiate an FMU")

    monkeypatch.setattr(instance2.Fmu2Instance, "instantiate", refuse)
    monkeypatch.setattr(instance3.Fmu3Instance, "instantiate", refuse)
    orch = orchestration.load(ORCH / "quarter_car_parallel_inerter.json", algorithm="gauss-seidel")
    return orch, _plan.build(orch, TRACK)


def test_signal_table_holds_every_connectable_variable_once(quarter_car):
    orch, plan = quarter_car
    table = plan.table
    for i, info in orch.fmus.items():  # the quarter car logs "*": every output is fetched
        connectable = {n for n, v in info.variables.items() if v.causality in ("input", "output")
                       and v.type != "String"}
        assert set(table.variables[i]) == connectable
    slots = sorted(table.slot.values())
    assert slots == list(range(table.n_signals))
    # regions are contiguous, in instance order: outputs, driven inputs, then inputs nothing drives
    reg = table.regions
    assert [reg[i].start for i in orch.instances][0] == 0
    for a, b in zip(list(orch.instances), list(orch.instances)[1:]):
        assert reg[a].end == reg[b].start
    for i, r in reg.items():
        outs = table.variables[i][:r.driven - r.start]
        assert all(orch.fmus[i].variables[n].causality == "output" for n in outs)
        assert all(orch.fmus[i].variables[n].causality == "input" for n in table.variables[i][r.driven - r.start:])
    # Gauss-Seidel without impedance coupling: nothing drives the body's impedance inputs
    assert table.variables["body"][reg["body"].undriven - reg["body"].start:] == [
        "top.z.F", "F_ext"] + [f"{p}.z.{q}" for p in ("top", "bottom") for q in "KCB"]
    assert (table.residual, table.iterations) == (table.n_signals, table.n_signals + 1)
    # the master's own signals: loop residual, iterations, step, step error, each connection's coupling energy
    assert table.master == ["master.loop_residual", "master.iterations", "master.h", "master.step_error"] + [
        f"master.coupling_energy.{c}" for c in ("body.bottom.z", "wheel.top.z", "wheel.bottom.z")]
    assert table.external0 == table.n_signals + len(table.master)
    assert table.tear0 == table.external0 + len(TRACK)
    assert table.size == table.tear0 + len(plan.schedule.torn)


def test_evaluation_gathers_what_the_connections_say(quarter_car):
    orch, plan = quarter_car
    slot = plan.table.slot
    source_of = {}
    for op in plan.eval_ops:
        for name, d, s in zip(op.inputs, op.input_slots, op.sources):
            assert slot[f"{op.instance}.{name}"] == d
            source_of[f"{op.instance}.{name}"] = s
    assert source_of["strut.top.z.x"] == slot["body.bottom.z.x"]
    assert source_of["body.bottom.z.F"] == slot["strut.top.z.F"]
    assert source_of["wheel.bottom.z.F"] == slot["tyre.top.z.F"]
    assert source_of["tyre.road.z.x"] == plan.table.external0
    assert source_of["tyre.road.z.v"] == plan.table.external0 + 1
    # the inerter's algebraic loop is torn at the strut's acceleration inputs
    assert set(plan.schedule.torn) <= {"strut.top.z.a", "strut.bottom.z.a"} and plan.schedule.torn
    for k, t in enumerate(plan.schedule.torn):
        assert source_of[t] == plan.table.tear0 + k
    # every batch gathers before its ops run: no op reads an output written later in its own batch
    for batch in plan.init:
        written = set()
        for k in batch.ops:
            assert not set(plan.eval_ops[k].sources) & written
            written |= set(plan.eval_ops[k].output_slots)


def test_steps_say_where_each_input_is_used(quarter_car):
    orch, plan = quarter_car
    names = [f"{s.instance}.{n}" for s in sorted(plan.steps, key=lambda s: s.start) for n in s.inputs]
    assert [plan.table.slot[n] for n in names] == list(plan.in_slots)
    theta = dict(zip(names, plan.theta))
    assert theta["body.bottom.z.F"] == 0.5 and theta["strut.top.z.x"] == 1.0 and theta["tyre.road.z.x"] == 1.0
    assert [names[p] for p in plan.external_pos] == TRACK
    # Gauss-Seidel: the bodies (state outputs x, v) step before the elements that read them
    order = [s.instance for s in plan.steps]
    assert order.index("body") < order.index("strut") and order.index("wheel") < order.index("tyre")
    strut = next(s for s in plan.steps if s.instance == "strut")
    fresh = {names[p]: plan.table.name_of(s) for p, s in zip(strut.fresh_end.pos, strut.fresh_end.slot)}
    # the strut's kinematics come fresh from the bodies' steps (and the tyre's, gathered in the same go)
    assert {k: v for k, v in fresh.items() if k.startswith("strut.")} == {
        "strut.top.z.x": "body.bottom.z.x", "strut.top.z.v": "body.bottom.z.v",
        "strut.bottom.z.x": "wheel.top.z.x", "strut.bottom.z.v": "wheel.top.z.v"}
    assert {k: v for k, v in fresh.items() if k.startswith("tyre.")} == {
        "tyre.top.z.x": "wheel.bottom.z.x", "tyre.top.z.v": "wheel.bottom.z.v"}
    body = next(s for s in plan.steps if s.instance == "body")
    assert {"bottom.z.x", "bottom.z.v"} <= set(body.prelim)


def test_plan_of_jacobi_reads_no_fresh_values():
    orch = orchestration.load(ORCH / "quarter_car_parallel_inerter.json", algorithm="jacobi")
    plan = _plan.build(orch, TRACK)
    assert [s.instance for s in plan.steps] == list(orch.instances)
    assert all(not s.fresh_end and not s.fresh_mid and not s.prelim for s in plan.steps)
    assert [k for b in plan.after_step for k in b.ops] == list(range(len(plan.eval_ops)))


def test_plan_reads_only_what_is_consumed_or_logged():
    orch = orchestration.load(ORCH / "car_002_S1.json")
    plan = _plan.build(orch, [it.target for it in orch.track_inputs])
    # the car logs rail*.sumY but not rail*.xi_y: an output nobody reads is never fetched
    assert "rail1.sumY" in plan.table.slot and "rail1.xi_y" not in plan.table.slot
    plan = _plan.build(orch, [it.target for it in orch.track_inputs], logging=False)
    assert "rail1.sumY" not in plan.table.slot and "rail1.wheelset.y.F" in plan.table.slot


def test_impedance_plan_of_the_quarter_car():
    """auto: each body force input takes its element's blocked force (F + B·a) and the G terms K·x, C·v."""
    orch = orchestration.load(ORCH / "quarter_car_parallel_inerter.json", algorithm="auto")
    plan = _plan.build(orch, TRACK)
    name = plan.table.name_of
    imp = plan.impedance
    forces = [name(s) for s in imp.force_slots]
    assert forces == ["body.bottom.z.F", "wheel.top.z.F", "wheel.bottom.z.F"]
    prods = sorted((name(d), name(b), name(a)) for d, b, a in zip(imp.prod_dst, imp.prod_b, imp.prod_a))
    assert prods == [("body.bottom.z.F", "strut.top.z.B", "strut.top.z.a"),
                     ("wheel.top.z.F", "strut.bottom.z.B", "strut.bottom.z.a")]
    terms = sorted((forces[r], name(k), name(x)) for r, k, x in zip(imp.g_row, imp.g_coef, imp.g_motion))
    assert terms == [("body.bottom.z.F", "body.bottom.z.C", "body.bottom.z.v"),
                     ("body.bottom.z.F", "body.bottom.z.K", "body.bottom.z.x"),
                     ("wheel.bottom.z.F", "wheel.bottom.z.C", "wheel.bottom.z.v"),
                     ("wheel.bottom.z.F", "wheel.bottom.z.K", "wheel.bottom.z.x"),
                     ("wheel.top.z.F", "wheel.top.z.C", "wheel.top.z.v"),
                     ("wheel.top.z.F", "wheel.top.z.K", "wheel.top.z.x")]
    # the bodies' impedance inputs are held over a step; the force inputs change (mid-step)
    names = [f"{s.instance}.{n}" for s in sorted(plan.steps, key=lambda s: s.start) for n in s.inputs]
    theta = dict(zip(names, plan.theta))
    assert theta["body.bottom.z.K"] == 0.0 and theta["body.bottom.z.F"] == 0.5
    body = next(s for s in plan.steps if s.instance == "body")
    assert body.inputs[:body.changing - body.start] == ["bottom.z.F"]
