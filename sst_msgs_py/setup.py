"""ament_python package sst_msgs_py: Interface contract of the SST suite (topic names, QoS, frames, message/numpy conversions) and MCAP rosbag2 recording and replay."""


from setuptools import find_packages, setup

PACKAGE = "sst_msgs_py"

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
    description="Interface contract of the SST suite (topic names, QoS, frames, message/numpy conversions) and MCAP rosbag2 recording and replay.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "sst_record = sst_msgs_py.bag.recorder:main",
            "sst_play = sst_msgs_py.bag.player:main",
            "sst_bag = sst_msgs_py.bag.cli:main",
        ],
    },
)
