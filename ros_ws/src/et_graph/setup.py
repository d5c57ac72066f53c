from setuptools import find_packages, setup

package_name = "et_graph"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", ["launch/sim_graph.launch.py"]),
        ("share/" + package_name + "/config", ["config/sim_graph.params.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ET Transport Maintainers",
    maintainer_email="maintainers@et-transport.dev",
    description="The launch-free orchestrator library: the graph as processes, episodes, recordings.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
)
