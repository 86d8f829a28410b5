"""rclpy helpers shared by the suite's nodes."""

from setuptools import find_packages, setup

PACKAGE = "impact_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Impact suite developers",
    maintainer_email="dev@impact-suite.invalid",
    description="Parameter tables, message validation and the node main loop of the impact suite.",
    license="Apache-2.0",
)
