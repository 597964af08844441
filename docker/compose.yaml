# Arena and N robots as separate containers (here N = 6, the paper's deployment).
# NOT exercised by CI here (no Docker engine on these machines). Usage:
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit arena
# The arena writes result.json into ./runs/latest on the host.
x-robot: &robot
  build: {context: .., dockerfile: docker/Dockerfile}
  environment: {ROS_DOMAIN_ID: "0", ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET}
  ipc: host  # Fast DDS shared memory between containers
services:
  arena:
    <<: *robot
    command: ["scripts/arena.sh", "--out", "/runs/latest", "--set", "robots.count=6"]
    volumes: ["../runs:/runs"]
  robot_1: {<<: *robot, command: ["scripts/robot.sh", "1", "1"]}
  robot_2: {<<: *robot, command: ["scripts/robot.sh", "2", "1"]}
  robot_3: {<<: *robot, command: ["scripts/robot.sh", "3", "1"]}
  robot_4: {<<: *robot, command: ["scripts/robot.sh", "4", "1"]}
  robot_5: {<<: *robot, command: ["scripts/robot.sh", "5", "1"]}
  robot_6: {<<: *robot, command: ["scripts/robot.sh", "6", "1"]}
