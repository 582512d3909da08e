"""Package list for setuptools (the rest of the metadata is in pyproject.toml).

The repository's ``scenarios/`` folder is installed as ``drake_gh/scenarios/``,
so that an installed wheel carries the shipped scenarios
(``drake_gh.files.shipped_scenarios_dir``); in a source checkout or an
editable install they are read from ``scenarios/`` beside the package.
"""

from setuptools import find_namespace_packages, setup

setup(
    packages=find_namespace_packages(include=["drake_gh", "drake_gh.*"]) + ["drake_gh.scenarios"],
    package_dir={"drake_gh.scenarios": "scenarios"},
)
