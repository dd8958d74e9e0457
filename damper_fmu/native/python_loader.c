/*
 * Loader shim for the ParticleDamper FMU (Linux).
 *
 * pythonfmu's binary leaves libpython's symbols unresolved: it works inside
 * a Python process, but a C or C++ importer would need LD_PRELOAD. This
 * library is linked against the build interpreter's libpython and added as a
 * NEEDED entry of the FMU binary. When the FMU binary is loaded, its
 * constructor
 *   1. re-opens libpython with RTLD_GLOBAL, so that the extension modules the
 *      embedded interpreter loads later (math, _struct, ...) find its symbols;
 *   2. unless Python is already running in this process or PYTHONHOME is set,
 *      sets the interpreter home to the build interpreter's sys.base_prefix,
 *      so that an embedded interpreter does not pick up another Python's
 *      standard library.
 * The two paths are compiled in by build_fmu.py (NOPD_LIBPYTHON,
 * NOPD_PYTHON_HOME): the FMU is tied to that Python installation.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#define NOPD_WIDEN2(x) L##x
#define NOPD_WIDEN(x) NOPD_WIDEN2(x)

__attribute__((constructor)) static void nopd_load_python(void)
{
    if (dlopen(NOPD_LIBPYTHON, RTLD_NOW | RTLD_GLOBAL) == NULL) {
        fprintf(stderr, "ParticleDamper FMU: cannot load %s: %s\n", NOPD_LIBPYTHON, dlerror());
        return;
    }
    if (!Py_IsInitialized() && getenv("PYTHONHOME") == NULL) {
        static wchar_t home[] = NOPD_WIDEN(NOPD_PYTHON_HOME);
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wdeprecated-declarations"
        Py_SetPythonHome(home);
#pragma GCC diagnostic pop
    }
}
