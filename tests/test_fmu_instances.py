"""Instances: independence, memory over many cycles, reset."""

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from damper_fmu.component.dynamics import OUTPUT_NAMES, DamperCore
from damper_fmu.component.model import DamperParameters
from damper_fmu.importer.fmi import FmuInstance
from fmi_helpers import instance

ROOT = Path(__file__).resolve().parents[1]



def test_instances_with_different_parameters_do_not_interfere(fmu):
    configs = [dict(packing_ratio=0.35, particle_density=17000.0),
               dict(packing_ratio=0.8, particle_density=7858.0, coefficient_set=1),
               dict(packing_ratio=0.57, amplitude_mode=1, frequency_source=1)]
    cores = [DamperCore(DamperParameters(**c), 30.0) for c in configs]
    insts = [FmuInstance(fmu, name=f"hole{i}") for i in range(len(configs))]
    try:
        for inst, c in zip(insts, configs):
            inst.initialize(frequency=30.0, **c)
        h = 5e-4
        for k in range(200):          # interleaved steps, different inputs each
            for j, (inst, core) in enumerate(zip(insts, cores)):
                v = (0.01 + 0.02 * j) * math.sin(2 * math.pi * 30.0 * k * h + j)
                inst.set(velocity=v, frequency=30.0)
                inst.step(k * h, h)
                expected = core.step(k * h, h, v, 30.0)
                assert inst.get(*OUTPUT_NAMES) == list(expected), f"instance {j}, step {k}"
        masses = [inst.get("particle_mass")[0] for inst in insts]
        assert len(set(masses)) == 3, masses
    finally:
        for inst in insts:
            inst.close()


def _rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        pages = int(fh.read().split()[1])

    return pages * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


def test_500_instantiate_free_cycles_grow_memory_less_than_20mb(fmu):

    def cycle(k):
        with instance(fmu, name=f"c{k}", packing_ratio=0.3 + 0.0005 * k) as fm:
            for j in range(5):
                fm.set(velocity=0.01 * j)
                fm.step(j * 1e-3, 1e-3)

    for k in range(20):          # warm-up: imports, allocator pools
        cycle(k)
    start = _rss_mb()
    for k in range(500):
        cycle(k)
    growth = _rss_mb() - start
    assert growth < 20.0, f"resident memory grew {growth:.1f} MB over 500 cycles"


def test_reset_returns_every_variable_to_its_start_value(fmu):
    md = fmu.model_description
    names = [v.name for v in md.modelVariables]
    fresh = FmuInstance(fmu, name="fresh")
    try:
        initial = fresh.get(*names)
    finally:
        fresh.close()
    starts = {v.name: (v.start if v.type == "String" else float(v.start))
              for v in md.modelVariables if v.start is not None}
    for name, value in zip(names, initial):
        if name in starts:
            assert value == starts[name], f"{name}: {value} vs start {starts[name]}"
    with instance(fmu, packing_ratio=0.7, hole_depth=0.03, coefficient_set=1,
                  frequency=50.0) as fm:
        for k in range(50):
            fm.set(velocity=0.05 * math.sin(k), frequency=50.0)
            fm.step(k * 1e-3, 1e-3)
        changed = fm.get(*names)
        assert changed != initial, "nothing changed before reset"
        fm.reset()
        after = fm.get(*names)
        for name, a, b in zip(names, after, initial):
            assert a == b, f"{name} after reset: {a}, start {b}"
        fm.initialize(0.0)              # usable again after reset
        fm.set(velocity=0.01)
        fm.step(0.0, 1e-3)
        assert fm.get("energy")[0] > 0.0


def test_free_after_fatal_does_not_crash_the_importer(fmu_path, tmp_path):
    """pythonfmu 0.7.0 releases its objects twice after a fatal; the slave copes."""
    script = tmp_path / "fatal.py"
    script.write_text(textwrap.dedent(f"""
        import gc
        from damper_fmu.importer.fmi import ExtractedFmu, FmuInstance
        fmu = ExtractedFmu({str(fmu_path)!r})
        for k in range(30):
            inst = FmuInstance(fmu)
            inst.slave.setupExperiment(startTime=0.0)
            inst.slave.enterInitializationMode()
            try:                        # above its max: fmi2Error, the value passed on
                inst.set(packing_ratio=2.0)
                raise SystemExit("fmi2SetReal accepted packing_ratio = 2 (max 1)")
            except Exception as err:
                assert "status 3" in str(err), err
            try:
                inst.slave.exitInitializationMode()
                raise SystemExit("exitInitializationMode accepted packing_ratio = 2")
            except Exception as err:
                assert "fatal" in str(err), err
            inst.close()
            gc.collect()
        fmu.close()
        print("survived")
    """))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=120, env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert done.returncode == 0 and "survived" in done.stdout, \
        f"exit {done.returncode}\n{done.stdout}\n{done.stderr[-2000:]}"
