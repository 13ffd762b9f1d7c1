"""ament_python package sst_stiffness: Castigliano compliance model and OpenSees finite-element model of the SST manipulator; stiffness and deflection-compensator nodes."""


from setuptools import find_packages, setup

PACKAGE = "sst_stiffness"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SST maintainers",
    maintainer_email="maintainers@sst-robotics.org",
    description="Castigliano compliance model and OpenSees finite-element model of the SST manipulator; stiffness and deflection-compensator nodes.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "stiffness_node = sst_stiffness.nodes.stiffness_node:main",
            "compensator_node = sst_stiffness.nodes.compensator_node:main",
        ],
    },
)
