"""Build script of the ``ums_control`` ament_python package.

Works for ``colcon build`` (ament_python) and for a plain ``pip install .``:

* the console scripts (``ums-control``, ``ums-*-node``) go to ``<prefix>/bin``, both
  under pip and colcon (no ``install_scripts`` in ``setup.cfg``), with a first line
  naming the interpreter the package was installed into;
* ``ros2 run`` looks in ``lib/ums_control/``: there go four small ``/bin/sh`` wrappers
  (``plant_node`` ...) as ``data_files`` (a wheel cannot put scripts anywhere but
  ``bin``), each ``exec``-ing its console script at ``../../bin/`` relative to itself,
  so a node never runs with whatever ``python3`` comes first on ``PATH``, and
  ``ros2 pkg executables ums_control`` lists each node once.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "ums_control"
NODE_EXECUTABLES = sorted(glob("resource/bin/*"))

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench", "bench.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.py"))),
        (f"share/{PACKAGE}/foxglove", sorted(glob("resource/foxglove/*.json"))),
        (f"share/{PACKAGE}/mjcf", sorted(glob("resource/mjcf/*.xml"))),
        (f"lib/{PACKAGE}", NODE_EXECUTABLES),
    ],
    python_requires=">=3.10",
    install_requires=[
        "numpy>=1.24",
        "pyyaml>=6",
        "rosbags>=0.10",
        "mcap>=1.6",  # Writer.flush(), enable_data_crcs
        "mcap-ros2-support>=0.5",
        "matplotlib>=3.7",
        "tqdm>=4.60",
        # CPU and memory of the node processes in `ums-control benchmark` (small, well kept)
        "psutil>=5",
        # systems of class (1) from expressions: derivatives, x1d, lambdify (core/class1.py)
        "sympy>=1.12",
    ],
    extras_require={
        # ROS 2 Jazzy from PyPI wheels, for machines without an apt-installed Jazzy.
        # ROS users with /opt/ros/jazzy sourced install the package without this extra.
        "pypi-ros": [
            "ros-jazzy-rclpy[fastrtps]",
            "ros-jazzy-common-interfaces",
        ],
        # The MuJoCo plant engine (engine: mujoco, ums_control.core.mujoco_fjm).
        "mujoco": ["mujoco>=4.0"],
        "test": [
            "pytest>=7",
            "pytest-xdist>=3",
            "pytest-timeout>=2",
            "hypothesis>=6",
            "scipy>=1.10",
            "ruff>=0.5",
            "mypy>=1.8",
            "types-PyYAML",
            "colcon-core",
            "colcon-ros",
            "colcon-python-setup-py",
        ],
        # Studies (ums-control montecarlo / sweep / tune): tasks on dask.distributed,
        # CMA-ES for the robust gain search, scipy.stats.qmc for Latin hypercubes, numba
        # for the compiled vessel step (core/usv_kernel.py; without it the same numbers,
        # slower). `make setup` installs `studies`.
        "dask": ["dask[distributed]>=2024.1"],
        "studies": ["dask[distributed]>=2024.1", "cma>=3.3", "scipy>=1.10", "numba>=0.60"],
    },
    zip_safe=True,
    maintainer="ums_control developers",
    maintainer_email="ums-control@example.com",
    description="Observer-based sliding mode control of underactuated mechanical systems (ROS 2).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "ums-control = ums_control.cli:main",
            "ums-plant-node = ums_control.ros.plant_node:main",
            "ums-observer-node = ums_control.ros.observer_node:main",
            "ums-controller-node = ums_control.ros.controller_node:main",
            "ums-recorder-node = ums_control.ros.recorder_node:main",
        ],
    },
)
