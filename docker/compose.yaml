# The simulated ROS 2 graph (sim, server, agents, recorder, orchestrator) in one container.
#   docker compose -f docker/compose.yaml up --build
#   ROS_DOMAIN_ID=57 docker compose -f docker/compose.yaml up     # another domain id
# Untested here (no container engine on the build machines); see docs/docker.md.
name: et-transport

services:
  sim-graph:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: sim-graph
      args:
        # Empty: torch from the default index (the CUDA build; the build stops unless
        # ET_ALLOW_CUDA_TORCH=1). Set TORCH_INDEX_URL in the shell to a CPU-only index.
        TORCH_INDEX_URL: ${TORCH_INDEX_URL:-}
        ET_ALLOW_CUDA_TORCH: ${ET_ALLOW_CUDA_TORCH:-0}
    image: et-transport:sim
    # No network at all: every node runs in this container and talks over loopback
    # (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, set by the entrypoint), so nothing can leave it.
    network_mode: none
    # Fast DDS also uses shared memory between the container's processes; Docker's default
    # /dev/shm is 64 MB.
    shm_size: 256mb
    environment:
      ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-42}
      # Loopback-only discovery (the entrypoint's default); "subnet" would be meaningless
      # with network_mode none.
      ET_DISCOVERY: localhost
    # As the image's CMD, plus the domain id: run_graph.py otherwise picks a random one.
    command:
      - python3
      - scripts/run_graph.py
      - --policy
      - policies/pushing-event
      - --episodes
      - "3"
      - --out
      - /data/demo
      - --domain-id
      - ${ROS_DOMAIN_ID:-42}
    volumes:
      # MCAP recording, episodes.json, run.png and the node logs: /data/demo/ in the volume.
      - et-data:/data
    init: true

volumes:
  et-data:
