# The arena and N robots as separate containers (here N = 6, the paper's deployment), each
# running the same script as on a host (scripts/arena.sh, scripts/robot.sh INDEX SEED).
# CI runs this file as it is with podman-compose (docker/check.sh; docs/docker.md) and
# compares the result with the same deployment on a host. Usage, from the repo root:
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit
# The arena writes result.json (and trajectory.csv) into ./runs/latest on the host.
# Another N: set robots.count=N on the arena and list robot_1 ... robot_N (one service each:
# each robot needs its own index, so `--scale` cannot make them).
x-colcos: &colcos
  build: {context: .., dockerfile: docker/Dockerfile}
  environment:
    ROS_DOMAIN_ID: "0"
    # Containers on the compose network find each other by multicast, not over loopback.
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    # UDP only: containers do not share /dev/shm, so Fast DDS shared memory cannot work.
    FASTDDS_BUILTIN_TRANSPORTS: UDPv4
services:
  arena:
    <<: *colcos
    command: ["scripts/arena.sh", "--out", "/runs/latest", "--set", "robots.count=6",
              "--set", "trial.seed=1"]
    volumes: ["../runs:/runs"]
  robot_1: {<<: *colcos, command: ["scripts/robot.sh", "1", "1"]}
  robot_2: {<<: *colcos, command: ["scripts/robot.sh", "2", "1"]}
  robot_3: {<<: *colcos, command: ["scripts/robot.sh", "3", "1"]}
  robot_4: {<<: *colcos, command: ["scripts/robot.sh", "4", "1"]}
  robot_5: {<<: *colcos, command: ["scripts/robot.sh", "5", "1"]}
  robot_6: {<<: *colcos, command: ["scripts/robot.sh", "6", "1"]}
