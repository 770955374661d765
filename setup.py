"""Compiled parts of phs_blocks, built by ``pip install`` (Cython; nothing else at build time).

Everything else is in pyproject.toml. The extensions are optional: where they cannot be built,
phs_blocks runs on its numpy path (and says so once).
"""

import sys

from Cython.Build import cythonize
from setuptools import Extension, setup

# No debug information (it made the integrator's module 4 MB, and every FMU carries it); C99
# complex arithmetic without the NaN-recovery calls of Annex G: the integrator checks for
# non-finite values itself, and the products here stay far from overflow.
FLAGS = ["-g0"] if sys.platform != "win32" else []
COMPLEX = dict(define_macros=[("CYTHON_CCOMPLEX", "1")],
               extra_compile_args=FLAGS + (["-fcx-limited-range"] if sys.platform != "win32" else []))

EXTENSIONS = [
    Extension("phs_blocks.blocks._kernels", ["phs_blocks/blocks/_kernels.pyx"], optional=True,
              extra_compile_args=FLAGS),
    Extension("phs_blocks.simulate._radau", ["phs_blocks/simulate/_radau.pyx"], optional=True, **COMPLEX),
]

setup(ext_modules=cythonize(EXTENSIONS, compiler_directives={"language_level": 3}, quiet=True))
