"""Install the pure-maths package and the arm description it loads by default."""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "impact_dynamics"
ROOT_CONFIG = Path("..", "..", "config")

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
                str(ROOT_CONFIG / name)
                for name in ("arm.urdf", "planar_4r.urdf", "panda.urdf", "body_regions.yaml")
            ],
        ),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Impact suite developers",
    maintainer_email="dev@impact-suite.invalid",
    description="Pinocchio-based mathematics of impact control and impact planning.",
    license="Apache-2.0",
)
