"""Build hook: the models of ``check all`` ship with the package.

``encodings/`` stays the one source of the models; building a wheel copies
its ``.kyx`` files (with ``flawed/``) and ``parameters.toml`` into the
package as ``drillsmt/models``, where an installed drillsmt finds them
(``drillsmt.options.ENCODINGS``). Everything else is in pyproject.toml.
"""

import glob
import os
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
PATTERNS = ("*.kyx", "flawed/*.kyx", "parameters.toml")


class build_py_with_models(build_py):
    def run(self):
        super().run()
        src = os.path.join(HERE, "encodings")
        dest = os.path.join(self.build_lib, "drillsmt", "models")
        for pattern in PATTERNS:
            for f in glob.glob(os.path.join(src, pattern)):
                target = os.path.join(dest, os.path.relpath(f, src))
                os.makedirs(os.path.dirname(target), exist_ok=True)
                shutil.copyfile(f, target)


setup(cmdclass={"build_py": build_py_with_models})
