"""The runtime opened once: a command's FMI calls counted."""

from __future__ import annotations

import fmpy
import fmpy.fmi2
import pytest

import beam_host.runtime
import damper_fmu.importer.fmi
import damper_fmu.packaging.fmu_file
from beam_host import cli


@pytest.fixture
def counted(monkeypatch):
    """Counts of check_fmu, fmpy's unzip and fmi2Instantiate while a test runs."""
    counts = {"check_fmu": 0, "extract": 0, "instantiate": 0}

    def wrap(owner, name, key):
        real = getattr(owner, name)

        def counting(*args, **kwargs):
            counts[key] += 1
            return real(*args, **kwargs)

        monkeypatch.setattr(owner, name, counting)

    wrap(damper_fmu.packaging.fmu_file, "check_fmu", "check_fmu")
    wrap(damper_fmu.importer.fmi, "check_fmu", "check_fmu")      # imported by name there
    wrap(beam_host.runtime, "check_fmu", "check_fmu")   # and there
    wrap(damper_fmu.importer.fmi, "extract", "extract")
    wrap(fmpy.fmi2.FMU2Slave, "instantiate", "instantiate")
    return counts


@pytest.mark.slow
def test_a_cosim_frf_opens_the_fmu_once_and_each_hole_once(tmp_path, fmu_path, counted):
    status = cli.main(["frf", "--method", "cosim", "--fmin", "20", "--fmax", "24", "--df", "1",
                       "--workers", "1", "--fmu", str(fmu_path), "--out", str(tmp_path)])
    assert status == 0
    assert counted["check_fmu"] == 1, f"check_fmu called {counted['check_fmu']} times"
    assert counted["extract"] == 1, f"the FMU unzipped {counted['extract']} times"
    assert counted["instantiate"] == 4, \
        f"{counted['instantiate']} instances for 4 holes: one per hole"


def test_an_hb_frf_opens_the_fmu_once_too(tmp_path, fmu_path, counted):
    status = cli.main(["frf", "--method", "hb", "--fmax", "100", "--fmu", str(fmu_path),
                       "--out", str(tmp_path)])
    assert status == 0
    assert (counted["check_fmu"], counted["extract"], counted["instantiate"]) == (1, 1, 4), \
        counted


def test_a_library_call_never_builds_the_fmu(monkeypatch, tmp_path):
    """Without the default FMU a library call says how to build it and builds
    nothing; only the command line's first use (ensure_fmu) builds."""
    import damper_fmu.packaging.build
    from beam_host.case import default_case
    from beam_host.runtime import Runtime
    from beam_host.interop.ssp import write_ssp
    from damper_fmu.packaging.fmu_file import FmuError

    missing = tmp_path / "dist" / "ParticleDamper.fmu"
    monkeypatch.setattr(damper_fmu.packaging.fmu_file, "default_fmu_path", lambda: missing)

    def no_build(*args, **kwargs):
        raise AssertionError("a library call built the FMU")

    monkeypatch.setattr(damper_fmu.packaging.build, "build", no_build)
    for call in (lambda: Runtime().fmu_path,
                 lambda: write_ssp(default_case(), tmp_path / "rig.ssp")):
        with pytest.raises(FmuError) as err:
            call()
        assert "python -m damper_fmu build" in str(err.value) and str(missing) in str(err.value), \
            str(err.value)
    assert not missing.exists() and not (tmp_path / "rig.ssp").exists()
