from setuptools import find_packages, setup

package_name = "et_core"

setup(
    name=package_name,
    version="0.1.0",
    # find_packages so that sub-packages (et_core.tasks and its task folders) are installed too.
    packages=find_packages(exclude=["test", "test.*"]),
    # Task configurations shipped inside the package, one folder per task (found by name by
    # et_core.config.load_task_config, which globs et_core/tasks/*/*.yaml).
    package_data={package_name: ["tasks/*/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ET Transport Maintainers",
    maintainer_email="maintainers@et-transport.dev",
    description="Pure-Python core of the transport task (no ROS imports).",
    license="Apache-2.0",
    # setuptools >= 79 ignores tests_require; use an extra instead.
    extras_require={"test": ["pytest"]},
)
