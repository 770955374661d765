"""The model's values recomputed in C from the blocks' parameters (engine/values.c,
blocks_linear.c, tolerances.c; phs_blocks.core.values): for every shipped scenario and random values
of every settable parameter, the C-rebuilt model is the Python-assembled plan of the scenario with
those values, array for array and bit for bit; the tolerances computed in C are Python's; a run on
the C-rebuilt model is the run of the Python-assembled system, bit for bit; parameters that
change the structure are refused with a message naming them.

Every comparison is against what Python assembles from scratch with the same values
(``apply_parameters(...).build(reuse=False)``, ``Scenario.with_values(...).build(reuse=False)``), or against the Python
blocks themselves, never against the engine's own earlier outputs."""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.scenario.shipped import shipped_scenario, shipped_scenarios
from phs_blocks.core.block import entries as block_entries
from phs_blocks.core.engine_model import entries
from phs_blocks.core.values import ValuesTemplate, describe, block_outputs
from phs_blocks.engine import parametric as P
from phs_blocks.engine.model_file import read, write
from phs_blocks.fmu.interface import apply_parameters, fmu_interface
from phs_blocks.scenario import values as SV
from phs_blocks.simulate import simulate_system
from phs_blocks.simulate.tolerances import input_energy, state_scales, tolerances

from tolerance_reference import input_energies

#: the arrays a parametric rebuild writes (the model file's names)
VALUE_ARRAYS = ("K.data", "R.data", "JR.data", "mass.data", "x_rest", "de_const", "df_const", "jrh_coef", "E_vals")

WITH_BLOCKS = {
    "blocks": {"tip": {"class": "PointMass", "m": 1.0e-3}, "hub": {"class": "RotaryInertia", "J": 2.0e-8},
               "spring": {"class": "SpringDamper", "k": 4.0, "c": 2.0e-3},
               "twist": {"class": "TorsionalSpringDamper", "k": 2.0e-3, "c": 1.0e-6}},
    "connections": [["tip.p", "beam.p_v[tip]"], ["hub.p", "beam.p_psi[tip]"], ["spring.q", "beam.v[tip]"],
                    ["spring.p", "beam.p_v[tip]"], ["twist.q", "beam.psi[6]"], ["twist.p", "beam.p_psi[6]"]],
}


def with_blocks(name: str) -> pb.Scenario:
    """A shipped scenario with the shipped attachments on its beam (scenario blocks)."""
    data = pb.load_scenario(shipped_scenario(name)).to_dict()
    data.update(WITH_BLOCKS, name=f"{name}-with-blocks")
    return pb.Scenario.from_dict(data)


def scenarios() -> list[tuple[str, pb.Scenario]]:
    out = [(name, pb.load_scenario(shipped_scenario(name))) for name in shipped_scenarios()]
    out += [(f"{name}+blocks", with_blocks(name)) for name in ("paper-6-chambers-tip-load",
                                                                "paper-6-chambers-tip-control-exact")]
    return out


SCENARIOS = scenarios()
IDS = [name for name, _ in SCENARIOS]


@pytest.fixture(scope="module", params=SCENARIOS, ids=IDS)
def case(request):
    name, sc = request.param
    system = sc.build(reuse=False)
    return name, sc, system, SV.ScenarioTemplate(sc, system), fmu_interface(sc, system)


def random_values(interface, rng, share: float = 0.5) -> dict[str, float]:
    """Random values of the FMU's settable parameters: each beam and block parameter, and for
    each chamber parameter the shared name or the per-chamber ones or both (precedence)."""
    values = {}
    for p in interface.parameters:
        if p.target == "nominal":
            continue
        if p.target == "chamber" and rng.uniform() > share:
            continue
        start = p.start if p.start else 1.0
        low = 0.9 if p.field == "L_p" else 0.6  # L_p stays above L_v (0.01 m of 0.015)
        values[p.name] = float(start * rng.uniform(low, 1.5))
    return values


def assert_model_is_plan(model, plan_entries: dict, template_entries: dict) -> dict[str, float]:
    """The C model's values are the plan's, bit for bit; the structure is the template's. Returns
    the largest relative difference per array (all 0)."""
    worst = {}
    for name in VALUE_ARRAYS + tuple(k for k in plan_entries if k.endswith(".par")):
        ours, theirs = P.values(model, name), np.asarray(plan_entries[name], float).ravel()
        assert ours.shape == theirs.shape, name
        worst[name] = float(np.max(np.abs(ours - theirs) / np.maximum(np.abs(theirs), 1e-300), initial=0.0))
        assert np.array_equal(ours, theirs), (name, worst[name])
    for name, value in plan_entries.items():  # the structure: every other array is the template's
        if name in worst or name.endswith(".par"):
            continue
        assert np.array_equal(np.ravel(template_entries[name]), np.ravel(value)), name
    return worst


# -- each block class against its Python block --------------------------------------------------------
def _python_outputs(block, spec) -> dict:
    """The Python block's values at the slots of its C description."""
    n_local = len(block.states()) + len(block.references())
    kin = np.array([s.kinetic for s in block.states()] + [r.kinetic for r in block.references()], bool)
    out = {}
    for kind, matrix, size in (("K", block.stiffness(), n_local), ("R", block.structure()[1], None),
                               ("M", block.mass_matrix() if kin.any() else None, int(kin.sum()))):
        if matrix is None:
            continue
        size = size or np.shape(matrix)[0]
        for r, c, v in zip(*block_entries(matrix, (size, size))):
            out[(kind, int(r), int(c))] = v
    for i, s in enumerate(block.states()):
        out[("x", i)] = s.rest
    return out


def _blocks_of_every_class(rng):
    from phs_blocks.blocks.relative import RelativeChamberElectrics, RelativeHydraulicCoupling

    nodes = tuple(np.concatenate([[0.0], np.cumsum(rng.uniform(0.004, 0.02, 7))]))
    ch = dict(L_p=0.015 * rng.uniform(0.9, 1.3), L_v=0.01, L_e=0.01 * rng.uniform(0.8, 1.2), X_h=0.002,
              w=0.075 * rng.uniform(0.8, 1.2), h_f=18e-6, eps_r=2.2, eps0=8.854e-12, R=10.0 * rng.uniform(0.5, 2),
              r=20.0 * rng.uniform(0.5, 2), L_ind=140.0 * rng.uniform(0.5, 2), alpha=30.5 * rng.uniform(0.5, 2),
              beta=2.4 * rng.uniform(0, 2))
    hy = dict(L_p=ch["L_p"], L_v=0.01, K_l=400.0 * rng.uniform(0.5, 2), K_f=3.0 * rng.uniform(0.5, 2),
              eta=rng.uniform(0.1, 1))
    beam = dict(nodes=nodes, E=2.66e7 * rng.uniform(0.5, 2), I=5e-14 * rng.uniform(0.5, 2), rho=2000.0,
                A=1.5e-5 * rng.uniform(0.5, 2), a_M=5e-6 * rng.uniform(0, 2), a_K=0.0228 * rng.uniform(0, 2))
    M = rng.uniform(1e-7, 3e-7, (3, 3))
    return [pb.EulerBernoulliBeam(**beam), pb.GeometricallyExactBeam(**beam, axial_penalty=rng.uniform(50, 200)),
            pb.ChamberElectrics(**ch), RelativeChamberElectrics(**ch), pb.HydraulicCoupling(**hy),
            RelativeHydraulicCoupling(**hy),
            pb.LumpedSheet(K_f=tuple(rng.uniform(1, 4, 3)), M_H=tuple(rng.uniform(1e-7, 3e-7, 3)),
                           b=tuple(rng.uniform(1e-5, 1e-4, 3))),
            pb.LumpedSheet(K_f=tuple(rng.uniform(1, 4, 3)), M_H=M @ M.T + 1e-7 * np.eye(3), b=1e-4 * np.eye(3)),
            pb.PointMass(m=rng.uniform(1e-4, 1e-2)), pb.RotaryInertia(J=rng.uniform(1e-9, 1e-7)),
            pb.SpringDamper(k=rng.uniform(1, 10), c=rng.uniform(0, 1e-2)),
            pb.TorsionalSpringDamper(k=rng.uniform(1e-4, 1e-2), c=rng.uniform(0, 1e-5)),
            pb.IdaPbcController(n_angles=3, k_P=rng.uniform(0, 1), k_D=rng.uniform(1e-3, 1e-2), k_I=1.0,
                                velocity_filter=rng.uniform(10, 100), k_v=0.1, tip_filter=rng.uniform(5, 50),
                                tip_stiffness=rng.uniform(0.5, 2), xi_stiffness=rng.uniform(0.5, 2))]


@pytest.mark.parametrize("seed", range(4))
def test_each_shipped_block_class_computes_in_c_what_its_python_block_does(seed):
    rng = np.random.default_rng(seed)
    for block in _blocks_of_every_class(rng):
        spec = describe(block)
        assert spec is not None, type(block).__name__
        out = block_outputs(spec)
        python = _python_outputs(block, spec)
        for k, slot in enumerate(spec.slots):
            if slot[0] in ("K", "R", "M", "x"):
                assert out[k] == python.get(slot, 0.0), (type(block).__name__, slot, out[k], python.get(slot))
        matrix_slots = {s for s in spec.slots if s[0] in ("K", "R", "M", "x")}
        assert set(python) <= matrix_slots | {s for s, v in python.items() if v == 0}, type(block).__name__
        # the kernels' parameter rows: the class's stack of the block or its parts
        for kind in ("energy", "ports", "dissipation"):
            slots = [(k, s) for k, s in enumerate(spec.slots) if s[0] == kind]
            if not slots:
                continue
            if kind == "energy" and block.energy_parts() is not None:
                parts = [p for p, _ in block.energy_parts()]
            elif kind == "dissipation":
                parts = [p for p, _, _ in block.dissipation_parts()]
            else:
                parts = [block]
            kernel = type(parts[0]).compiled_kernel()
            stacked = type(parts[0]).stack(parts)
            for k, (_, part, col) in slots:
                assert out[k] == np.asarray(getattr(stacked, kernel.parameters[col]))[part], (kind, part, col)
        # natural scales, at random magnitudes of the ports they read
        mags = rng.uniform(0, 2000, len(spec.magnitude_ports))
        ours = P.block_scales(P.block_class(spec.class_name), spec.par, spec.geom, mags, len(block.states()))
        theirs = np.asarray(block.natural_scales(dict(zip(spec.magnitude_ports, mags))), float)
        if isinstance(block, pb.LumpedSheet) and np.count_nonzero(np.asarray(block.M_H) - np.diag(np.diag(block.M_H))):
            # a full inertia: Cholesky and Jacobi here, LAPACK's eigenvalues of M^-1 K there
            assert np.allclose(ours, theirs, rtol=1e-13, atol=0), type(block).__name__
        else:
            assert np.array_equal(ours, theirs), (type(block).__name__, ours, theirs)


def test_a_block_refuses_values_out_of_range_naming_the_field():
    spec = describe(pb.ChamberElectrics(L_p=0.015, L_v=0.01, L_e=0.01, X_h=0.002, w=0.075, h_f=18e-6, eps_r=2.2,
                                        eps0=8.854e-12, R=10.0, r=20.0, L_ind=140.0, alpha=30.5, beta=2.4))
    cls = P.block_class(spec.class_name)
    for field, value, why in (("L_ind", 0.0, "must be positive"), ("r", -1.0, "must not be negative"),
                              ("L_p", 0.009, "must exceed L_v"), ("alpha", float("nan"), "must be finite")):
        par = spec.par.copy()
        par[spec.names.index(field)] = value
        with pytest.raises(P.ParameterRefused, match=f"{field}.*{why}"):
            P.block_values(cls, par, spec.geom, len(spec.slots))


# -- whole scenarios -------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(3))
def test_the_c_rebuilt_model_is_the_python_assembled_plan_for_random_values_of_every_parameter(case, seed):
    name, sc, system, template, interface = case
    rng = np.random.default_rng(seed + 100 * IDS.index(name))
    values = random_values(interface, rng)
    model = P.variant(template.model, values)  # the FMU's names, its precedence
    python = apply_parameters(sc, interface, values).build(reuse=False)
    worst = assert_model_is_plan(model, entries(python.plan), read(template.blob))
    assert max(worst.values()) == 0.0
    # the tolerances computed in C are Python's, for random magnitudes of the inputs
    magnitudes = rng.uniform(0, 2000, system.plan.n_inputs)
    magnitudes[rng.uniform(size=magnitudes.size) < 0.3] = 0.0
    signals = [pb.Constant(float(u)) for u in magnitudes]
    settings = sc.simulation.solver()
    ours = P.tolerances(model, magnitudes, settings.rtol, settings.atol_factor)
    assert np.array_equal(ours, tolerances(python, signals, 1.0, settings))
    assert np.array_equal(P.scales(model, magnitudes), state_scales(python, dict(zip(python.input_names,
                                                                                      magnitudes))))


def test_the_python_variant_is_the_python_assembled_system(case):
    """Scenario.with_values names (shared, per chamber, key paths, blocks) through the template."""
    name, sc, system, template, interface = case
    rng = np.random.default_rng(7)
    values = {"K_f": 2.0 * rng.uniform(0.5, 1.5), "alpha_2": 31.0 * rng.uniform(0.5, 1.5),
              "chambers[0].eta": rng.uniform(0.1, 1.0), "L_p_3": 0.015 * rng.uniform(1.0, 1.3)}
    if sc.beam is not None:
        values.update(E=2.66e7 * rng.uniform(0.5, 1.5), a_K=0.02 * rng.uniform(0.5, 1.5))
    if sc.blocks:
        values.update({"spring.k": 3.0 * rng.uniform(0.5, 1.5), "tip.m": 2e-3 * rng.uniform(0.5, 1.5)})
    new, variant = SV.variant(sc, values, system)
    assert new == sc.with_values(values)
    python = new.build(reuse=False)
    assert_model_is_plan(variant.plan.cache["engine_model"], entries(python.plan), read(template.blob))
    for a, b in zip(entries(variant.plan).items(), entries(python.plan).items()):
        assert a[0] == b[0] and np.array_equal(np.asarray(a[1]), np.asarray(b[1])), a[0]
    # the variant's blocks are the new ones (what Python's tolerances and plots read)
    assert [type(s.block) for s in variant.scale_sources] == [type(s.block) for s in python.scale_sources]
    assert all(s.block == t.block for s, t in zip(variant.scale_sources, python.scale_sources))


def _run(sc, system, t_end=None):
    t_end = sc.simulation.t_end if t_end is None else t_end
    return simulate_system(system, sc.input_signals(system), t_end, sc.simulation.output_interval,
                           sc.simulation.solver())


def _assert_same_run(ours, theirs):
    peak = np.max(np.abs(theirs.x), axis=0)
    tip = int(np.argmax(np.ptp(theirs.x, axis=0)))
    worst = np.max(np.abs(ours.x[:, tip] - theirs.x[:, tip])) / peak[tip]
    assert worst <= 1e-9
    assert np.array_equal(ours.x, theirs.x)  # the same numbers: the same run
    assert np.array_equal(ours.E_supplied, theirs.E_supplied) and np.array_equal(ours.E_dissipated,
                                                                                 theirs.E_dissipated)


@pytest.mark.parametrize("name,sc", [pytest.param(n, s, marks=pytest.mark.slow) if "curl" in n else (n, s)
                                     for n, s in SCENARIOS], ids=IDS)
def test_a_run_on_the_c_rebuilt_model_is_the_run_of_the_python_assembled_system(name, sc):
    rng = np.random.default_rng(11 + IDS.index(name))
    system = sc.build(reuse=False)
    template = SV.ScenarioTemplate(sc, system)
    interface = fmu_interface(sc, system)
    values = random_values(interface, rng, share=0.3)
    values = {k: v for k, v in values.items() if not k.startswith(("R", "r_", "h_f", "X_h"))}  # runs stay cheap
    t_end = 2.0 if "curl" in name else None
    python = apply_parameters(sc, interface, values).build(reuse=False)
    theirs = _run(sc, python, t_end)
    variant = template.system_of(P.variant(template.model, values))
    _assert_same_run(_run(sc, variant, t_end), theirs)
    # the same run from the engine alone with its own tolerances (what a standalone FMU does)
    from phs_blocks.engine import run as engine_run
    from phs_blocks.simulate.methods import engine_settings
    from phs_blocks.simulate.run import TIME_TOL, output_times
    from phs_blocks.simulate.signals import engine_spec

    settings = sc.simulation.solver()
    t_end = sc.simulation.t_end if t_end is None else t_end
    signals = sc.input_signals(python)
    mags = [s.magnitude(t_end) for s in signals]
    model = variant.plan.cache["engine_model"]
    atol = P.tolerances(model, mags, settings.rtol, settings.atol_factor)
    assert np.array_equal(atol, tolerances(python, signals, t_end, settings))
    y0 = np.concatenate([python.to_descriptor(python.x0), [0.0, 0.0]])
    out = engine_run(model, engine_settings(settings, "radau"), atol, [engine_spec(s, t_end)[0] for s in signals],
                     t_end, TIME_TOL, y0, output_times(t_end, sc.simulation.output_interval), None)
    assert np.array_equal(out.Y[:, :-2], theirs.x)


def test_the_input_energy_of_the_engine_and_of_scipy_agree_as_far_as_the_conditioning_lets_them():
    """The energy of a voltage's response agrees with scipy's SuperLU to rounding; a tip force's
    response is poorly conditioned (normal equations, condition ~1e14): SuperLU and LAPACK differ
    from each other as much as from the engine's band LU."""
    for name in ("paper-6-chambers-tip-load", "paper-6-chambers-tip-control", "multi-actuator-2-voltages",
                 "low-scale-4-chambers", "paper-6-chambers-curl"):
        sc = pb.load_scenario(shipped_scenario(name))
        system = sc.build(reuse=False)
        signals, t_end = sc.input_signals(system), sc.simulation.t_end
        splu = input_energies(system, signals, t_end)
        dense = input_energies(system, signals, t_end, solver="dense")
        total = input_energy(system, signals, t_end)
        reference = float(np.sum(np.abs(splu)))
        for k, input_name in enumerate(system.input_names):
            if splu[k] == 0:
                continue
            spread = abs(dense[k] - splu[k]) / abs(splu[k])
            if input_name.startswith("u_"):
                assert spread <= 1e-14
            else:
                assert spread <= 1e-6
        voltage = sum(abs(splu[k]) for k, n in enumerate(system.input_names) if n.startswith("u_"))
        bound = 1e-14 if voltage > 0 else 1e-6
        assert abs(total - reference) <= bound * reference, (name, total, reference)


# -- what cannot change ---------------------------------------------------------------------------
def test_parameters_that_change_the_structure_are_refused_by_the_engine_naming_them():
    sc = pb.load_scenario(shipped_scenario("paper-6-chambers-pulse"))
    template = SV.ScenarioTemplate(sc)
    info = {p.name: p for p in P.parameters(template.model)}
    for name in ("L_e", "L_v", "L_e_3", "L_v_6", "start_2", "chamber4.electrics.L_e", "chamber1.hydraulics.L_v"):
        assert info[name].fixed and "coupling point" in info[name].why or "along the strip" in info[name].why
        with pytest.raises(P.ParameterRefused, match=f"^{name.replace('.', '[.]')} is fixed: it moves"):
            P.variant(template.model, {name: info[name].start * 1.1})
        P.variant(template.model, {name: info[name].start})  # its own value changes nothing
    for name in ("E", "K_f", "K_f_3", "alpha", "eta_2", "L_p", "beam.a_K", "chamber2.electrics.R"):
        assert not info[name].fixed, name
    assert P.index_of(template.model, "nodes") < 0 and P.index_of(template.model, "beam.nodes") < 0
    with pytest.raises(pb.PhsBlocksError, match="L_e_2.*fixed"):
        SV.variant(pb.load_scenario(shipped_scenario("paper-6-chambers-tip-load")).replace(beam=replace(
            sc.beam, nodes=None, max_element_length=0.004)), {"L_e_2": 0.0095})
    # the low-scale model has no mesh: there L_e and L_v are values
    low = SV.ScenarioTemplate(pb.load_scenario(shipped_scenario("low-scale-4-chambers")))
    low_info = {p.name: p for p in P.parameters(low.model)}
    assert not low_info["L_e"].fixed and not low_info["L_v_2"].fixed and low_info["start"].fixed
    # the controller's number of angles
    model = pb.Interconnection("ctl")
    model.add("c", pb.IdaPbcController(n_angles=2, k_P=0.1, k_D=1e-3, k_I=0.5))
    for port in ("rate[1]", "rate[2]", "tip_rate", "error"):
        model.expose(f"c.{port}", port.replace("[", "").replace("]", ""))
    t = ValuesTemplate(model.assemble())
    assert t.parameters["c.n_angles"].fixed
    with pytest.raises(P.ParameterRefused, match="c.n_angles is fixed"):
        t.variant({"c.n_angles": 3})
    v = t.variant({"c.k_D": 2e-3, "c.tip_filter": 20.0})
    python = pb.Interconnection("ctl")
    python.add("c", pb.IdaPbcController(n_angles=2, k_P=0.1, k_D=2e-3, k_I=0.5, tip_filter=20.0))
    for port in ("rate[1]", "rate[2]", "tip_rate", "error"):
        python.expose(f"c.{port}", port.replace("[", "").replace("]", ""))
    assert_model_is_plan(v.plan.cache["engine_model"], entries(python.assemble().plan), read(t.blob))


def test_a_value_that_is_zero_in_the_build_is_fixed_where_its_entries_have_no_place():
    data = pb.load_scenario(shipped_scenario("paper-6-chambers-tip-load")).to_dict()
    data.update(WITH_BLOCKS)
    data["blocks"]["spring"]["c"] = 0.0
    data["beam"]["rayleigh"] = {"a_M": 0.0, "a_K": 0.0228}
    sc = pb.Scenario.from_dict(data)
    system = sc.build(reuse=False)
    template = SV.ScenarioTemplate(sc, system)
    info = {p.name: p for p in P.parameters(template.model)}
    # c = 0 removes an entry of R: fixed, and the engine says why
    assert info["spring.c"].fixed and "0 in the build" in info["spring.c"].why
    with pytest.raises(P.ParameterRefused, match="spring[.]c is fixed: it is 0 in the build"):
        P.variant(template.model, {"spring.c": 1.0})
    # a chamber's drift resistance r = 0 (a block may have it, a scenario may not)
    model = sc.interconnection()
    block = dict(model.blocks())["chamber2.electrics"]
    model.replace("chamber2.electrics", replace(block, r=0.0))
    zero = ValuesTemplate(model.assemble())
    assert zero.parameters["chamber2.electrics.r"].fixed and not zero.parameters["chamber1.electrics.r"].fixed
    with pytest.raises(P.ParameterRefused, match="chamber2.electrics.r is fixed: it is 0 in the build"):
        zero.variant({"chamber2.electrics.r": 5.0})
    # a_M = 0 keeps R's entries (a_K fills them): settable, and the same plan as Python's
    assert not info["a_M"].fixed
    interface = fmu_interface(sc, system)
    model = P.variant(template.model, {"a_M": 1e-5, "spring.k": 5.0})
    python = apply_parameters(sc, interface, {"a_M": 1e-5, "spring.k": 5.0}).build(reuse=False)
    assert_model_is_plan(model, entries(python.plan), read(template.blob))


def test_a_block_without_c_formulas_keeps_its_build_values_and_the_rest_varies():
    class Torsion(pb.TorsionalSpringDamper):  # a subclass: the engine has no formulas for it
        pass

    sc = pb.load_scenario(shipped_scenario("paper-6-chambers-pulse"))
    beam = sc.beam.block(sc.chambers)

    def build(E):
        model = pb.curling_actuator(replace(beam, E=E), sc.chambers)
        model.add("twist", Torsion(k=2e-3, c=1e-6))
        model.connect("twist.q", "beam.psi[6]")
        model.connect("twist.p", "beam.p_psi[6]")
        return model.assemble()

    template = ValuesTemplate(build(beam.E))
    assert template.parameters["twist.k"].fixed and "no C formulas" in template.parameters["twist.k"].why
    variant = template.variant({"beam.E": 3.1e7})
    assert_model_is_plan(variant.plan.cache["engine_model"], entries(build(3.1e7).plan), read(template.blob))


# -- the engine's own face: rebuild in place, refusals that change nothing, threads ----------------------
def test_rebuild_in_place_and_a_refused_rebuild_changes_nothing():
    sc = pb.load_scenario(shipped_scenario("paper-6-chambers-tip-load"))
    system = sc.build(reuse=False)
    blob = write(SV.parametric_entries(sc, system))
    from phs_blocks.engine import Model

    model = Model(blob)
    before = {k: P.values(model, k) for k in VALUE_ARRAYS}
    P.set_parameter(model, "K_f", 2.5)
    P.set_parameter(model, "E", 3.0e7)
    P.rebuild(model)
    python = sc.with_values(K_f=2.5, E=3.0e7).build(reuse=False)
    assert_model_is_plan(model, entries(python.plan), read(blob))
    rebuilt = {k: P.values(model, k) for k in VALUE_ARRAYS}
    P.set_parameter(model, "chamber2.hydraulics.L_p", 0.0101)
    P.set_parameter(model, "chamber2.electrics.L_p", 0.0101)
    P.set_parameter(model, "chamber3.hydraulics.L_p", 0.009)  # below L_v: refused by the block
    with pytest.raises(P.ParameterRefused, match="chamber3.hydraulics.L_p = 0.009: must exceed L_v"):
        P.rebuild(model)
    for k in VALUE_ARRAYS:
        assert np.array_equal(P.values(model, k), rebuilt[k])
    with pytest.raises(P.ParameterRefused, match="must be positive"):
        P.set_parameter(model, "K_f_2", -1.0)
    with pytest.raises(P.ParameterRefused, match="not finite"):
        P.set_parameter(model, "E", float("inf"))
    # writing every start back is the build again
    for p in P.parameters(model):
        P.set_parameter(model, p.name, p.start)
    P.rebuild(model)
    for k in VALUE_ARRAYS:
        assert np.array_equal(P.values(model, k), before[k])


def test_variants_made_and_run_in_threads_share_the_structure_and_give_the_serial_numbers():
    sc = pb.load_scenario(shipped_scenario("paper-6-chambers-pulse"))
    system = sc.build(reuse=False)
    template = SV.ScenarioTemplate(sc, system)
    values = [{"K_f": 2.0 + 0.25 * i, "alpha": 28.0 + i} for i in range(6)]

    def run(v):
        return _run(sc, template.system_of(P.variant(template.model, v)), t_end=1.0).x

    serial = [run(v) for v in values]
    results = [None] * len(values)

    def work(i):
        results[i] = run(values[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(values))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(a, b) for a, b in zip(results, serial))


def test_a_damaged_values_entry_is_refused_with_a_message():
    from phs_blocks.core.errors import EngineError
    from phs_blocks.engine import Model

    sc = pb.load_scenario(shipped_scenario("paper-6-chambers-pulse"))
    data = SV.parametric_entries(sc)
    for name, change in (("values.K.src", lambda a: a + 10**6), ("values.inst_class", lambda a: a * 0 + 99),
                         ("values.df_c", lambda a: -a - 1), ("values.inst_geom", lambda a: a[:-1]),
                         ("values.param_target", lambda a: a + 10**6)):
        damaged = dict(data)
        damaged[name] = change(np.asarray(data[name]))
        with pytest.raises(EngineError, match="model file"):
            Model(write(damaged))


# -- the engine alone, under the sanitizers -----------------------------------------------------------
HOST = __import__("pathlib").Path(__file__).parent / "c" / "values_model.c"
ENGINE = __import__("pathlib").Path(__file__).resolve().parents[1] / "phs_blocks" / "engine"
#: long enough to cross the inputs' first jumps, short enough for valgrind
T_SHORT = 0.6


def _build_host(tmp, flags):
    import os
    import shutil
    import subprocess

    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    out = tmp / ("values_model_" + "_".join(f.strip("-").replace("=", "").replace(",", "") for f in flags))
    done = subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", *flags, f"-I{ENGINE}", str(HOST),
                           *sorted(map(str, ENGINE.glob("*.c"))), "-lm", "-o", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0 or "sanitize" in " ".join(flags), done.stderr[-3000:]
    return out if done.returncode == 0 else None


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("values_host")
    sanitized = _build_host(tmp, ["-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                                  "-fno-omit-frame-pointer"])
    plain = _build_host(tmp, ["-g", "-O2"])
    return tmp, sanitized, plain


HOST_CASES = {
    "paper-6-chambers-tip-load": ({"K_f": 2.4, "E": 3.1e7, "alpha_3": 27.0, "eta_2": 0.35},
                                  {"a_K": 0.03, "L_ind_6": 120.0}, {"L_e_2": 0.011}, {"L_p_4": 0.009}),
    "paper-6-chambers-curl": ({"K_f": 2.4, "E": 3.1e7, "beta_3": 1.5}, {"rho": 2100.0, "a_M": 7e-6},
                              {"L_v": 0.011}, {"L_p": 0.0099}),
    "low-scale-4-chambers": ({"K_f_2": 2.2, "L_e": 0.011}, {"alpha": 29.0, "r_1": 25.0}, {"start_1": 0.01},
                             {"L_p_3": 0.008}),
}


def _host_file(name):
    from phs_blocks.engine import library
    from phs_blocks.engine.model_file import signal_entries
    from phs_blocks.simulate.run import TIME_TOL, output_times
    from phs_blocks.simulate.signals import engine_spec

    sc = pb.load_scenario(shipped_scenario(name))
    set_, var, fixed, refused = HOST_CASES[name]
    system = sc.build(reuse=False)
    data = dict(SV.parametric_entries(sc, system))
    settings = sc.simulation.solver()
    signals = sc.input_signals(system)
    times = output_times(T_SHORT, T_SHORT / 12)
    data.update({"run.method": library.RADAU, "run.stages": settings.radau_stages, "run.rtol": settings.rtol,
                 "run.max_step": settings.max_step, "run.max_steps": settings.max_steps, "run.t_end": T_SHORT,
                 "run.time_tol": TIME_TOL, "run.atol_factor": settings.atol_factor,
                 "run.magnitudes": [s.magnitude(T_SHORT) for s in signals],
                 "run.y0": np.concatenate([system.to_descriptor(system.x0), [0.0, 0.0]]), "run.times": times})
    for i, s in enumerate(signals):
        data.update(signal_entries(i, engine_spec(s, T_SHORT)[0]))
    for what, values in (("set", set_), ("variant", var), ("fixed", fixed), ("refused", refused)):
        names = list(values)
        data[f"test.{what}"] = np.frombuffer("".join(names).encode(), np.uint8).astype(np.int64)
        data[f"test.{what}_at"] = np.concatenate([[0], np.cumsum([len(k) for k in names])]).astype(np.int64)
        data[f"test.{what}_values"] = np.array([values[k] for k in names], float)
    # in process, from Python's assembly of the scenario with those values (L_e of the low-scale
    # model is not an FMU parameter: Scenario.with_values reads every name)
    expected = []
    for values in (set_, {**set_, **var}):
        python = sc.with_values(values).build(reuse=False)
        atol = tolerances(python, signals, T_SHORT, settings)
        traj = simulate_system(python, signals, T_SHORT, T_SHORT / 12, settings)
        expected.append((atol, np.column_stack([traj.x, traj.E_supplied, traj.E_dissipated])))
    return write(data), expected, system.n_states + 2, times.size


@pytest.mark.slow
@pytest.mark.parametrize("name", list(HOST_CASES))
def test_the_rebuild_runs_clean_in_a_c_host_under_the_sanitizers_and_valgrind(hosts, name):
    import os
    import shutil
    import subprocess

    tmp, sanitized, plain = hosts
    if sanitized is None and shutil.which("valgrind") is None:
        pytest.skip("neither AddressSanitizer nor valgrind is available here")
    blob, expected, N, nt = _host_file(name)
    model = tmp / f"{name}.bin"
    model.write_bytes(blob)
    runs = []
    if sanitized is not None:
        env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=3",
                   UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=4")
        command = [str(sanitized), str(model), str(tmp / f"{name}-asan.out")]
        done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
        if "LeakSanitizer has encountered a fatal error" in done.stderr:  # ptrace not allowed here
            env["ASAN_OPTIONS"] = env["ASAN_OPTIONS"].replace("detect_leaks=1", "detect_leaks=0")
            done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "runtime error" not in done.stderr and "AddressSanitizer" not in done.stderr
        runs.append(tmp / f"{name}-asan.out")
    if shutil.which("valgrind") is not None and plain is not None:
        out = tmp / f"{name}-valgrind.out"
        done = subprocess.run(["valgrind", "--error-exitcode=5", "--leak-check=full", "--errors-for-leak-kinds=all",
                               "--quiet", str(plain), str(model), str(out)], capture_output=True, text=True,
                              timeout=1800)
        assert done.returncode == 0, done.stderr[-3000:]
        runs.append(out)
    assert runs
    for out in runs:
        values = np.fromfile(out, dtype=np.float64)
        at = 0
        for atol, Y in expected:  # the C host's tolerances and runs are the in-process ones, bit for bit
            assert np.array_equal(values[at:at + N], atol)
            at += N
            assert np.array_equal(values[at:at + nt * N].reshape(nt, N), Y)
            at += nt * N
