"""Independent jobs over a process pool and a Dask cluster give the serial numbers."""

import shutil

import pytest

from beam_host.case import default_case
from beam_host.experiments.studies import run_study
from beam_host.runtime import Runtime
from damper_fmu.packaging.fmu_file import FmuBlob

VALUES = [0.35, 0.57, 0.8]


@pytest.fixture(scope="module")
def serial(fmu_path):
    with Runtime(fmu_path, workers=1) as runtime:
        return run_study(default_case(), "packing", VALUES, modes=1, runtime=runtime)


def test_study_over_a_local_process_pool_equals_serial(fmu_path, serial):
    with Runtime(fmu_path, workers=2) as runtime:
        assert run_study(default_case(), "packing", VALUES, modes=1,
                         runtime=runtime) == serial


def test_study_over_a_dask_cluster_equals_serial_and_ships_the_fmu_as_bytes(
        fmu_path, serial, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    copy = tmp_path / "ParticleDamper.fmu"
    shutil.copy2(fmu_path, copy)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            Runtime(FmuBlob.from_path(copy), scheduler=cluster.scheduler_address) as runtime:
        blob = runtime.spec().fmu
        assert isinstance(blob, FmuBlob) and blob.data == fmu_path.read_bytes()
        copy.unlink()            # the workers can only use the bytes
        result = run_study(default_case(), "packing", VALUES, modes=1, runtime=runtime)
    assert result == serial, (result, serial)
