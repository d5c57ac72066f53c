from setuptools import find_packages, setup

package_name = "et_server"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ET Transport Maintainers",
    maintainer_email="maintainers@et-transport.dev",
    description="ROS 2 communication server: broadcasts, field requests and communication cost accounting.",
    license="Apache-2.0",
    # setuptools >= 79 ignores tests_require; use an extra instead.
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "server_node = et_server.server_node:main",
            "recorder_node = et_server.recorder_node:main",
            "recover = et_server.recover:main",
        ],
    },
)
