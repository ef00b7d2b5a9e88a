"""No Docker engine runs here: check the Docker files statically against the repository."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parent.parent
DOCKER = REPO / 'docker'


def dockerfile_copies() -> list[str]:
    sources = []
    for line in (DOCKER / 'Dockerfile').read_text().splitlines():
        match = re.match(r'\s*COPY\s+(?:--\S+\s+)*(.+)\s+\S+\s*$', line)
        if match:
            sources.extend(match.group(1).split())
    return sources


def test_every_copy_source_of_the_dockerfile_exists() -> None:
    sources = dockerfile_copies()
    assert sources, 'the Dockerfile copies nothing'
    missing = [source for source in sources if not (REPO / source).exists()]
    assert missing == []


def test_the_bag_tool_pins_of_the_image_equal_the_lock_file() -> None:
    lock = dict(line.split('==') for line in (REPO / 'requirements.lock').read_text().splitlines()
                if '==' in line and not line.startswith('#'))
    for line in (DOCKER / 'requirements.txt').read_text().splitlines():
        if '==' in line and not line.startswith('#'):
            name, version = line.split('==')
            assert lock[name] == version, name


def test_every_compose_service_runs_a_real_entry_point() -> None:
    compose = yaml.safe_load((DOCKER / 'compose.yaml').read_text())
    assert compose['services']
    for name, service in compose['services'].items():
        command = service['command']
        assert command[:2] == ['ros2', 'run'], name
        package, executable = command[2], command[3]
        package_dir = REPO / 'ros_ws' / 'src' / package
        assert (package_dir / 'package.xml').exists(), f'{name}: no package {package}'
        if executable == 'wmds':
            setup = (package_dir / 'setup.py').read_text()
            assert "'wmds = wmds_bringup.cli:main'" in setup
            from wmds_bringup.cli import build_parser

            subcommand = command[4]
            assert subcommand in build_parser()._subparsers._group_actions[0].choices, name
        else:
            node = package_dir / package / 'nodes' / f'{executable}.py'
            assert node.exists(), f'{name}: no node module {node.relative_to(REPO)}'
            assert 'def main()' in node.read_text(), f'{name}: {executable} has no main()'
        if '--params-file' in command:
            params = command[command.index('--params-file') + 1]
            assert params == f'/run/wmds/params/{name}.yaml', name


def test_compose_runs_exactly_the_nodes_of_the_sim_node_set() -> None:
    compose = yaml.safe_load((DOCKER / 'compose.yaml').read_text())
    nodeset = yaml.safe_load(
        (REPO / 'ros_ws' / 'src' / 'wmds_bringup' / 'nodesets' / 'sim.yaml').read_text())
    node_services = {name for name, service in compose['services'].items()
                     if '--params-file' in service['command']}
    assert node_services == set(nodeset['nodes'])


def test_the_image_gives_every_process_the_launchers_dds_profile() -> None:
    # `ros2 run` nodes in the containers bypass the launcher, which sets the profile itself.
    match = re.search(r'^ENV FASTRTPS_DEFAULT_PROFILES_FILE=/opt/wmds/(\S+)$',
                      (DOCKER / 'Dockerfile').read_text(), re.MULTILINE)
    assert match, 'the Dockerfile sets no FASTRTPS_DEFAULT_PROFILES_FILE under /opt/wmds'
    # The image builds with the same colcon layout as the workspace here (WORKDIR /opt/wmds,
    # --install-base ros_ws/install), so the path must name the installed shipped profile.
    installed = REPO / match.group(1)
    from wmds_bringup.launcher import dds_profiles_path

    assert installed.exists(), installed
    assert installed.read_bytes() == dds_profiles_path().read_bytes()
