"""Install impact_bringup: its Python package, its executables and its config."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "impact_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (
            f"share/{PACKAGE}/config",
            [
                str(Path("..", "..", "config", name))
                for name in ("foxglove_layout.json", "fastdds_discovery.xml")
            ],
        ),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Impact suite developers",
    maintainer_email="dev@impact-suite.invalid",
    description=Path("package.xml")
    .read_text()
    .split("<description>")[1]
    .split("</description>")[0],
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "impact_experiments = impact_bringup.job.main:main",
            "impact_study = impact_bringup.study.cli:main",
            "impact_container = impact_bringup.graph.container:main",
        ],
        # the impact_rig fixture for users' own tests (impact_bringup.testing)
        "pytest11": ["impact_suite = impact_bringup.testing"],
    },
)
