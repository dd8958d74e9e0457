"""Reading the results: the drop, the verdicts, why a damped accelerance peak
moves up (against the host), the refined peaks on the FRF figures, file modes,
progress bars, and the public API's documented parameters."""

from __future__ import annotations

import inspect
import math
import os
import re
import stat
import subprocess
import sys

import numpy as np
import pytest

import beam_host as bh
from beam_host.solvers.harmonic import harmonic_balance
from beam_host.experiments.reading import accelerance_peak_ratio, drop_db, drop_percent, verdict, \
    zeta_from_peaks
from beam_host.structures.structure import assemble

EPS = np.finfo(float).eps


def test_drop_in_percent_and_db():
    assert drop_percent(400.0, 4.0) == pytest.approx(99.0, rel=1e-15), "1 % left"
    assert drop_db(400.0, 4.0) == pytest.approx(40.0, rel=1e-15), "a factor 100 is 40 dB"
    assert drop_db(1.0, 2.0) < 0 and drop_percent(1.0, 2.0) < 0, "a peak that rises"


@pytest.mark.parametrize("model,gamma,eta,want", [
    (0, 0.99, 0.1, "locked bed"), (0, 1.0, 0.5, "trusted"), (0, 1.0, 0.5000001,
                                                               "outside the bound"),
    (0, 30.0, 0.2, "trusted"), (1, 0.5, 0.0, "locked bed"), (1, 30.0, 0.0, "locked bed"),
    (1, 30.0, 0.02, "trusted"), (1, 2.0, 4 / math.pi + 1e-9, "outside the bound")])
def test_verdicts_follow_the_bounds(model, gamma, eta, want):
    assert verdict(model, gamma, eta) == want, (model, gamma, eta)


def _one_mode_case(tmp_path, f_n: float, zeta: float):
    """An imported modal structure of one mode (f_n, zeta), shape 1/sqrt(kg) at
    the tip T: its accelerance is w^2 / (w_n^2 - w^2 + 2 i zeta w_n w)."""
    (tmp_path / "shapes.csv").write_text("location,mode_1\nH,0.0\nT,1.0\n")
    (tmp_path / "case.toml").write_text(
        f'[structure]\nkind = "modal"\nfrequencies = [{f_n}]\ndamping_ratios = [{zeta}]\n'
        'shapes = "shapes.csv"\n[measurement]\npoints = ["T"]\n[excitation]\npoint = "T"\n'
        '[[holes]]\nlocation = "H"\ndiameter = 0.01\ndepth = 0.012\n')
    return bh.load_case(tmp_path / "case.toml")


@pytest.mark.parametrize("zeta", [0.05, 0.2, 0.4, 0.6])
def test_the_accelerance_peak_of_one_damped_mode_is_above_its_natural_frequency(tmp_path,
                                                                                zeta):
    f_n = 12.0
    s = assemble(_one_mode_case(tmp_path, f_n, zeta), "empty")
    df = 1e-4 * f_n
    f = np.arange(0.5 * f_n, 2.0 * f_n, df)
    mag = np.abs(harmonic_balance(s, f, "T", 1.0).H[:, 0])
    i = int(np.argmax(mag))
    assert 0 < i < len(f) - 1, "the peak is inside the grid"
    want = f_n * accelerance_peak_ratio(zeta)
    assert abs(f[i] - want) <= df, f"peak at {f[i]} Hz, closed form {want} Hz (±{df})"
    # the peak's height: 1 / (2 zeta sqrt(1 - zeta^2)) per unit modal mass
    assert mag[i] == pytest.approx(1 / (2 * zeta * math.sqrt(1 - zeta ** 2)), rel=1e-6), \
        "peak height (grid error (df/f)^2 ~ 1e-8)"
    # and the drop read back gives the damping ratio
    assert zeta_from_peaks(0.003, 1 / (2 * 0.003 * math.sqrt(1 - 0.003 ** 2)), mag[i]) == \
        pytest.approx(zeta, rel=1e-5), "zeta from the drop"


def test_a_mode_damped_past_one_over_root_two_has_no_accelerance_peak(tmp_path):
    s = assemble(_one_mode_case(tmp_path, 12.0, 0.75), "empty")
    f = np.linspace(1.0, 600.0, 4000)
    mag = np.abs(harmonic_balance(s, f, "T", 1.0).H[:, 0])
    assert np.all(np.diff(mag) > 0), "|a/F| rises monotonically"
    assert accelerance_peak_ratio(0.75) == math.inf


def test_the_free_decay_of_the_same_mode_oscillates_below_it(tmp_path):
    """The other half of the explanation: a free decay at w_n sqrt(1 - zeta^2)."""
    zeta, f_n = 0.2, 12.0
    t = np.arange(0, 3.0, 1e-4)
    w_n, w_d = 2 * math.pi * f_n, 2 * math.pi * f_n * math.sqrt(1 - zeta ** 2)
    x = np.exp(-zeta * w_n * t) * np.cos(w_d * t)
    f1, z = bh.decay_fit(t, x, f_n, 5 * f_n)
    assert z == pytest.approx(zeta, rel=1e-6), "the decay fit's zeta (exact on a damped mode)"
    assert f1 == pytest.approx(f_n, rel=1e-6), "w_n from the damped frequency and the decay"


def test_the_frf_figure_marks_the_refined_peaks(tmp_path, monkeypatch):
    import beam_host.reports.plots as plots
    from beam_host.reports.plots import EMPTY_PEAK_LABEL, LOADED_PEAK_LABEL

    case = bh.default_case().with_options(backend="inprocess")
    res = bh.compute_frf(case, bh.sweep_frequencies(1, 100, 1), "hb")
    figures = []
    real = plots.finish_figure
    monkeypatch.setattr(plots, "finish_figure",
                        lambda fig, path, *a, **k: (figures.append(fig), real(fig, path, *a,
                                                                               **k))[1])
    bh.write_frf(tmp_path, res)
    fig, = figures
    tip = [ax for ax in fig.axes if ax.get_title() == "P6"][0]
    marks = {line.get_label(): line for line in tip.get_lines()}
    table = [p for p in res.peaks if p.point == 6]
    for label, f_key, a_key in ((EMPTY_PEAK_LABEL, "frequency_empty", "a_f"),
                                (LOADED_PEAK_LABEL, "frequency_loaded", "a_p")):
        line = marks[label]
        np.testing.assert_allclose(line.get_xdata(), [getattr(p, f_key) for p in table],
                                   rtol=1e-3,
                                   err_msg=f"{label}: frequencies")
        np.testing.assert_allclose(line.get_ydata(), [getattr(p, a_key) for p in table],
                                   rtol=1e-3,
                                   err_msg=f"{label}: heights (0.1 %)")
    # the 1 Hz grid misses the lightly damped empty peak by far more than that
    grid = np.abs(res.H_empty[:, 5]).max()
    assert grid < 0.5 * max(p.a_f for p in table), (grid, table)


def _modes(folder) -> dict:
    return {p.relative_to(folder).as_posix(): stat.S_IMODE(p.stat().st_mode)
            for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("mask,want", [(0o022, 0o644), (0o077, 0o600)])
def test_written_files_honour_the_umask(tmp_path, mask, want):
    def umask():
        os.umask(mask)

    commands = [["-m", "damper_fmu", "build", "--out", str(tmp_path / "fmu")],
                ["-m", "beam_host", "frf", "--method", "hb", "--fmax", "20", "--backend",
                 "inprocess", "--out", str(tmp_path / "frf")],
                ["-m", "beam_host", "export", "--kind", "modal", "--out",
                 str(tmp_path / "export")]]
    if mask == 0o077:
        commands = commands[1:]          # the FMU once is enough
    for cmd in commands:
        done = subprocess.run([sys.executable, *cmd], capture_output=True, text=True,
                              preexec_fn=umask, timeout=600)
        assert done.returncode == 0, done.stderr
    modes = _modes(tmp_path)
    assert len(modes) >= 5, modes
    wrong = {name: oct(m) for name, m in modes.items() if m != want}
    assert not wrong, f"under umask {oct(mask)} expected {oct(want)}: {wrong}"


@pytest.mark.slow
def test_progress_bars_only_on_a_terminal_or_when_asked(tmp_path):
    args = [sys.executable, "-m", "beam_host", "frf", "--method", "hb", "--fmax", "20",
            "--backend", "inprocess"]
    quiet = subprocess.run(args + ["--out", str(tmp_path / "a")], capture_output=True,
                           text=True, timeout=600)
    assert quiet.returncode == 0 and "harmonic balance" not in quiet.stderr, quiet.stderr
    loud = subprocess.run(args + ["--out", str(tmp_path / "b"), "--progress"],
                          capture_output=True, text=True, timeout=600)
    assert loud.returncode == 0 and "harmonic balance" in loud.stderr, loud.stderr


def _documented(doc: str) -> set:
    """The parameter names of a numpydoc "Parameters" section."""
    match = re.search(r"Parameters\n\s*-+\n(.*?)(\n\s*\n\s*[A-Z][a-z]+\n\s*-+\n|\Z)",
                      inspect.cleandoc(doc), re.S)
    if not match:
        return set()
    names = set()
    for line in match.group(1).splitlines():
        if line and not line[0].isspace() and ":" in line or line.startswith("**"):
            for name in line.split(":")[0].split(","):
                names.add(name.strip().lstrip("*"))
    return names


def test_every_public_function_documents_its_parameters_with_units():
    missing = {}
    for name in bh.__all__:
        obj = getattr(bh, name)
        if not inspect.isfunction(obj):
            continue
        params = [p for p in inspect.signature(obj).parameters]
        if not params:
            continue
        lacking = set(params) - _documented(obj.__doc__ or "")
        if lacking:
            missing[name] = sorted(lacking)
    assert not missing, f"public functions whose docstrings lack parameters: {missing}"
    # units: every physical parameter's entry names one in brackets
    for name, param in (("compute_frf", "freqs"), ("free_vibration", "duration"),
                        ("harmonic_balance", "force"), ("run_study", "values"),
                        ("sweep_frequencies", "df"), ("damping_vs_amplitude", "f2")):
        lines = inspect.cleandoc(getattr(bh, name).__doc__).splitlines()
        at = next(i for i, line in enumerate(lines) if re.match(rf"{param}\b.*:", line))
        entry = lines[at:at + 2]
        assert re.search(r"\[[^\]]+\]", " ".join(entry)), f"{name}({param}): no unit: {entry}"


def test_the_package_exports_what_it_lists_lazily():
    """Every name of __all__ is found on first use, and only those (a command
    imports only the modules it runs)."""
    assert set(bh.__all__) == set(bh._WHERE), set(bh.__all__) ^ set(bh._WHERE)
    for name in bh.__all__:
        assert getattr(bh, name) is not None, name
    with pytest.raises(AttributeError):
        getattr(bh, "no_such_name")
    done = subprocess.run([sys.executable, "-c", "import sys, beam_host.cli; "
                           "print('scipy.stats' in sys.modules, 'scipy.signal' in "
                           "sys.modules)"], capture_output=True, text=True, timeout=120)
    assert done.stdout.split() == ["False", "False"], done.stdout + done.stderr


def test_with_options_names_an_unknown_field():
    with pytest.raises(bh.InputError) as info:
        bh.default_case().with_options(particles="steel")
    assert "particles" in str(info.value) and "particle_set" in str(info.value), info.value


def test_the_case_states_the_dampers_defaults_once():
    """The embedded case file's [damper] keys and tungsten powder are the damper's
    own defaults (DamperParameters), and each hole's ``dampers[i]`` is the
    DamperParameters built from that hole's size and the shared table."""
    import tomllib
    from dataclasses import fields

    from beam_host.case import DEFAULT_CASE_TOML
    from damper_fmu.component.model import DamperParameters

    text = tomllib.loads(DEFAULT_CASE_TOML)
    defaults = {f.name: f.default for f in fields(DamperParameters)}
    defaults["table"] = defaults.pop("table_file")
    for name, value in text["damper"].items():
        assert value == defaults[name] and type(value) is type(defaults[name]), \
            f"[damper] {name} = {value!r}, the parameter table says {defaults[name]!r}"
    for name, value in text["particle_sets"]["tungsten"].items():
        assert value == defaults[name], f"tungsten {name} = {value!r}, not {defaults[name]!r}"
    case = bh.default_case()
    hole = case.holes[2]
    expected = DamperParameters(packing_ratio=case.packing_ratio, hole_diameter=hole.diameter,
                                hole_depth=hole.depth)
    assert case.dampers[2] == expected, (case.dampers[2], expected)
    assert len(case.dampers) == len(case.holes) == 4, case.dampers


def test_with_options_changes_the_damper_table_and_every_hole():
    case = bh.default_case()
    bed = case.with_options(bed_model=1, bed_restitution=0.3, packing_ratio=0.5)
    assert bed.bed_model == 1 and bed.damper.bed_restitution == 0.3, bed.damper
    assert all(p.bed_model == 1 and p.bed_restitution == 0.3 and p.packing_ratio == 0.5
               for p in bed.dampers), bed.dampers
    assert case.bed_model == 0 and case.dampers[0].bed_model == 0, "the original is unchanged"
    with pytest.raises(bh.CaseError) as info:
        case.with_options(bed_model=5)
    assert "damper.bed_model = 5" in str(info.value) and "{0, 1, 2}" in str(info.value), \
        info.value
    with pytest.raises(bh.InputError) as info:
        case.with_options(bed_modle=1)
    assert "bed_modle" in str(info.value) and "bed_model" in str(info.value), info.value


def test_damping_vs_amplitude_refuses_a_band_edge_for_the_next_mode():
    t = np.arange(0, 2.0, 1e-4)
    x = np.exp(-0.02 * t) * np.cos(2 * math.pi * 12 * t)
    with pytest.raises(ValueError, match="next mode"):
        bh.damping_vs_amplitude(t, x, 12.0, 10.0)


def test_the_dem_support_sentence_follows_the_loaded_peaks():
    """A closed form agrees with the DEM table at a peak when its loaded peak is
    within DEM_AGREEMENT_DB of the table's; the sentence names the model that
    agrees at the most peaks, or neither."""
    from beam_host.experiments.reading import DEM_AGREEMENT_DB, MODEL_NAMES, dem_support

    def rows(paper, bed):
        out = []
        for mode, dem in ((1, 100.0), (2, 10.0)):
            out += [dict(mode=mode, point="P6", model=MODEL_NAMES[2], a_p=dem),
                    dict(mode=mode, point="P6", model=MODEL_NAMES[0], a_p=dem * paper[mode - 1]),
                    dict(mode=mode, point="P6", model=MODEL_NAMES[1], a_p=dem * bed[mode - 1])]
        return out

    inside = 10 ** (0.99 * DEM_AGREEMENT_DB / 20)     # just within the band
    outside = 10 ** (1.01 * DEM_AGREEMENT_DB / 20)    # just beyond it
    text = dem_support(rows(paper=(1 / 30, 1 / 20), bed=(inside, 1 / inside)))
    assert text.endswith("So the DEM supports the bouncing bed."), text
    assert "paper's model agrees at 0 of 2" in text and "bouncing bed agrees at 2 of 2" \
        in text, text
    assert "-29.5 dB" in text, f"the worst gap, 20 log10(1/30) dB: {text}"
    text = dem_support(rows(paper=(outside, 1 / outside), bed=(1 / outside, 30)))
    assert text.endswith("So the DEM supports neither closed form."), text
    # a tie at 1 of 2: the nearer worst peak wins (30x against 2x)
    text = dem_support(rows(paper=(1.0, 1 / 30), bed=(2.0, 1.0)))
    assert text.endswith("So the DEM supports the bouncing bed."), text
    assert dem_support([dict(mode=1, point="P6", model=MODEL_NAMES[0], a_p=1.0)]) == "", \
        "no DEM rows: no sentence"


def test_a_shipped_dem_table_fits_the_default_rig_and_only_its_powder():
    """The shipped tables' headers record their setup; a table fits a case when
    every hole's powder and hole equal it (packing included)."""
    from beam_host.case import default_case
    from beam_host.dampers.dem_tables import matching_table, shipped_tables, table_setup
    from damper_fmu.component.table import read_table

    tables = shipped_tables()
    assert {t.parent.name for t in tables} >= {"default-rig-p0.40", "default-rig-p0.57"}, tables
    for path in tables:
        setup = table_setup(path)
        assert setup is not None, f"{path}: no '# setup:' header"
        assert path.read_text().startswith("# made by: python -m damper_fmu dem "), path
        grid = read_table(path)
        assert grid.frequencies[0] <= 11.0 and grid.frequencies[-1] >= 80.0, grid.frequencies
    case = default_case()
    assert matching_table(case).parent.name == "default-rig-p0.40", matching_table(case)
    assert matching_table(case.with_options(packing_ratio=0.57)).parent.name == \
        "default-rig-p0.57"
    assert matching_table(case.with_options(packing_ratio=0.5)) is None, "no table at 0.5"
    assert matching_table(case.with_options(particle_set="steel")) is None, "tungsten only"


def test_peaks_outside_the_dem_tables_grid_are_named():
    """V at a peak is Γ g / ω; a peak beyond the grid in f or V is listed, the
    others (and the closed forms' rows) are not."""
    from beam_host.experiments.reading import MODEL_NAMES, outside_table

    g, dem = 9.81, MODEL_NAMES[2]
    inside = dict(mode=1, point="P6", model=dem, frequency_loaded=12.0,
                  gamma=0.5 * 2 * math.pi * 12.0 / g)               # V = 0.5 m/s
    high_f = dict(inside, mode=3, frequency_loaded=211.0, gamma=2 * math.pi * 211.0 / g)
    fast = dict(inside, mode=2, gamma=7.0 * 2 * math.pi * 12.0 / g)  # V = 7 m/s
    other = dict(high_f, model=MODEL_NAMES[1])
    from damper_fmu.component.table import parse_table

    grid = parse_table("frequency,velocity_amplitude,damping,added_mass\n" + "".join(
        f"{f},{v},0.1,0.006\n" for f in (11.0, 80.0) for v in (0.003, 5.0)), "grid")
    text = outside_table([inside, high_f, fast, other], grid, g)
    assert "mode 3 at P6 (211 Hz, V = 1 m/s)" in text, text
    assert "mode 2 at P6 (12 Hz, V = 7 m/s)" in text, text
    assert "mode 1" not in text and text.count("mode ") == 2, text
    assert outside_table([inside, other], grid, g) == "", \
        "every DEM peak inside the grid: no sentence"


def _study(kind, values, a_p, masses):
    """A StudyResult of mode 1 at P6 with a_f = 100 and the given a_p and m_p."""
    from beam_host.solvers.peaks import Peak
    from beam_host.experiments.studies import StudyResult, StudyRow

    rows = tuple(StudyRow(v, Peak(1, 6, "P6", 12.0, 11.5, 100.0, a, m), (0.1,))
                 for v, a, m in zip(values, a_p, masses))
    return StudyResult(kind, 6, "P6", False, rows)


def test_the_papers_findings_are_read_from_the_studies_trends():
    """Δa = 100 - a_p; Δa/m_p constant within 25 % is the second finding. Each
    verdict follows from numbers chosen here, not from a run."""
    from beam_host.experiments.paper import findings

    # packing: Δa 20, 40, 60 over m_p 0.01, 0.02, 0.03 -> Δa/m_p 2000 each
    packing = _study("packing", [0.4, 0.6, 0.8], [80.0, 60.0, 40.0], [0.01, 0.02, 0.03])
    density = _study("density", [2500.0, 17000.0], [90.0, 50.0], [0.01, 0.05])
    aspect = _study("aspect", [0.5, 1.0, 2.0], [40.0, 50.0, 70.0], [0.02] * 3)
    got = findings({"packing": packing, "density": density, "aspect": aspect})
    assert [yes for _, _, yes in got] == [True, True, True, True], got
    assert "Δa/m_p 2000 → 2000 (max/min 1.00)" in got[1][1], got[1]
    # the same packing Δa over equal masses: Δa/m_p spreads 3x, the second finding fails
    flat = _study("packing", [0.4, 0.6, 0.8], [80.0, 60.0, 40.0], [0.02] * 3)
    # a density study where the heavier powder damps less: the third fails
    light = _study("density", [2500.0, 17000.0], [50.0, 90.0], [0.01, 0.05])
    got = findings({"packing": flat, "density": light, "aspect": aspect})
    assert [yes for _, _, yes in got] == [True, False, False, True], got
    # the rows are sorted by value before the trend is read
    shuffled = _study("packing", [0.8, 0.4, 0.6], [40.0, 80.0, 60.0], [0.03, 0.01, 0.02])
    assert findings({"packing": shuffled, "density": density, "aspect": aspect})[0][2], \
        "a study given out of order is read by increasing value"


def test_a_peak_states_its_drop_in_percent_and_decibels():
    from beam_host.solvers.peaks import Peak

    p = Peak(1, 6, "P6", 12.0, 11.5, 400.0, 4.0, 0.02)
    np.testing.assert_allclose([p.delta_a, p.delta_a_per_mass, p.reduction_percent,
                                p.reduction_db], [396.0, 19800.0, 99.0, 40.0], rtol=1e-14,
                               err_msg="a_f/a_p = 100: 99 % and 40 dB")
    assert Peak(1, 6, "P6", 12.0, 11.5, 400.0, 4.0, 0.0).delta_a_per_mass is None, \
        "no powder: eq 24 is undefined"
    assert p.row()["point"] == 6 and p.row("P6")["point"] == "P6", p.row()


def test_a_function_the_package_exports_stays_itself_once_every_module_is_loaded():
    """A submodule named like a function would replace it on the package once
    imported (``bh.transient`` would become the module)."""
    import importlib
    import pkgutil

    for info in pkgutil.walk_packages(bh.__path__, "beam_host."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)
    for name in bh.__all__:
        value = getattr(bh, name)
        assert not inspect.ismodule(value), f"bh.{name} is the module {value.__name__}"
