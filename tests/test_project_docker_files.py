"""docker/: the Dockerfile and compose.yaml agree with the scripts, and the tools that build
and run them (build-base.sh, check.sh, run by .ci/run) agree with the files.

docker/check.sh itself builds the images and runs the deployments with podman (CI).
"""

from __future__ import annotations

import re
import subprocess

import yaml
from support import BIN, ROOT

DOCKER = ROOT / "docker"


def compose() -> dict:
    return yaml.safe_load((DOCKER / "compose.yaml").read_text(encoding="utf-8"))


def dockerfile() -> list[tuple[str, str]]:
    """(instruction, arguments) of each Dockerfile line, continuation lines joined."""
    text = (DOCKER / "Dockerfile").read_text(encoding="utf-8").replace("\\\n", " ")
    lines = [line.strip() for line in text.splitlines()]
    return [tuple(line.split(None, 1)) for line in lines if line and not line.startswith("#")]


def env_of(instructions: list[tuple[str, str]]) -> dict[str, str]:
    env = {}
    for op, args in instructions:
        if op == "ENV":
            env.update(dict(pair.split("=", 1) for pair in args.split()))
    return env


def test_every_service_runs_an_existing_script_from_the_repository():
    services = compose()["services"]
    assert set(services) == {"arena"} | {f"robot_{i}" for i in range(1, 7)}
    for name, service in services.items():
        script = ROOT / service["command"][0]
        assert script.parent == ROOT / "scripts" and script.is_file(), (name, script)
        assert script.stat().st_mode & 0o111, f"{script} is not executable"
        assert service["build"] == {"context": "..", "dockerfile": "docker/Dockerfile"}
    for op, args in dockerfile():
        if op == "COPY":
            *sources, _ = args.split()
            assert all((ROOT / s).exists() for s in sources), args
        if op == "CMD":
            assert (ROOT / yaml.safe_load(args)[0]).is_file(), args


def test_robot_services_match_the_arena_count_and_seed():
    services = compose()["services"]
    arena = services["arena"]["command"]
    assert arena[0] == "scripts/arena.sh"
    # The arena's own arguments, checked by the arena itself (as deploy.sh does).
    check = subprocess.run([str(BIN / "colcos-arena"), *arena[1:], "--check"],
                           capture_output=True, text=True, check=True).stdout
    facts = dict(line.split() for line in check.splitlines())
    robots = sorted((s for s in services if s.startswith("robot_")),
                    key=lambda s: int(s.split("_")[1]))
    assert len(robots) == int(facts["robots"])
    for i, name in enumerate(robots, start=1):
        # scripts/robot.sh INDEX SEED: index = the service's number, seed = the arena's.
        assert services[name]["command"] == ["scripts/robot.sh", str(i), facts["seed"]], name
    assert facts["timing"] == "lockstep"


def test_environment_agrees_with_the_scripts():
    env_sh = (ROOT / "scripts" / "env.sh").read_text(encoding="utf-8")
    setup_sh = (ROOT / "scripts" / "setup.sh").read_text(encoding="utf-8")
    image_env = env_of(dockerfile())
    # setup.sh installs into $COLCOS_VENV and env.sh looks for colcos-arena there.
    assert 'COLCOS_VENV="${COLCOS_VENV:-' in env_sh and 'COLCOS_VENV="${COLCOS_VENV:-' in setup_sh
    venv = image_env["COLCOS_VENV"]
    assert image_env["PATH"].split(":")[0] == f"{venv}/bin"
    run = [args for op, args in dockerfile() if op == "RUN" and "setup.sh" in args]
    assert run == ["bash -c 'source scripts/setup.sh'"]
    # The image's Python is the one setup.sh accepts (the ROS wheels are 3.11 only).
    base = next(args for op, args in dockerfile() if op == "FROM")
    assert re.match(r"python:3\.11-", base), base
    assert "sys.version_info[:2] != (3, 11)" in setup_sh
    # Containers set the discovery range; env.sh keeps a value that is already set.
    assert ('ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"'
            in env_sh)
    for service in compose()["services"].values():
        env = service["environment"]
        assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == image_env[
            "ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"
        assert 0 <= int(env["ROS_DOMAIN_ID"]) <= 101
        assert env["FASTDDS_BUILTIN_TRANSPORTS"] == "UDPv4"
        assert set(env) == {"ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                            "FASTDDS_BUILTIN_TRANSPORTS"}


def test_the_base_image_is_tagged_as_the_dockerfile_base():
    base = next(args for op, args in dockerfile() if op == "FROM")
    build_base = (DOCKER / "build-base.sh").read_text(encoding="utf-8")
    # A short name on Docker Hub: docker.io/library/NAME.
    assert f"python=docker.io/library/{base}\n" in build_base


def test_tools_answer_help_and_refuse_unknown_options():
    for tool in ("build-base.sh", "check.sh"):
        script = DOCKER / tool
        assert script.stat().st_mode & 0o111, f"{script} is not executable"
        shown = subprocess.run([str(script), "--help"], capture_output=True, text=True)
        assert shown.returncode == 0 and shown.stdout.startswith(f"usage: docker/{tool}")
        refused = subprocess.run([str(script), "--colour"], capture_output=True, text=True)
        assert refused.returncode == 2
        assert refused.stderr == f"{tool}: unknown option '--colour' (see --help)\n"
    assert "77 podman cannot run here" in subprocess.run(
        [str(DOCKER / "check.sh"), "--help"], capture_output=True, text=True).stdout
    refused = subprocess.run([str(DOCKER / "check.sh"), "--no-build"], capture_output=True,
                             text=True)
    assert refused.returncode == 2 and "--no-build needs --dir DIR" in refused.stderr


def test_ci_runs_the_container_check_after_the_tests():
    lines = [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]
    assert lines.index("./test.sh -q") < lines.index("docker/check.sh || rc=$?")
    # Podman unavailable (77): a failure under CI=true, a skip elsewhere.
    assert 'if [ "$rc" = 77 ]; then' in lines and 'if [ "${CI:-}" = true ]; then' in lines
