"""colcon builds the package as a ROS 2 workspace would; its nodes run where ros2 run looks."""
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

from conftest import _domain_id

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)

ROOT = Path(__file__).resolve().parent.parent
_SKIP = {'.git', 'build', 'install', 'log', 'out', '__pycache__', '.pytest_cache',
         '.hypothesis'}


def _copy_sources(destination: Path):
    """The source tree, without virtual environments and build products."""
    def ignore(directory, names):
        return [n for n in names if n in _SKIP or n.startswith('.venv') or n.endswith('.egg-info')]
    shutil.copytree(ROOT, destination, ignore=ignore)


def test_colcon_build_installs_runnable_nodes(tmp_path):
    _copy_sources(tmp_path / 'src' / 'pneumatic_suspension')
    bin_dir = Path(sys.executable).parent
    env = dict(os.environ, PATH=f'{bin_dir}{os.pathsep}{os.environ["PATH"]}',
               ROS_DOMAIN_ID=str(_domain_id()))
    build = subprocess.run([str(bin_dir / 'colcon'), 'build', '--base-paths', 'src'],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout + build.stderr
    lib = tmp_path / 'install' / 'pneumatic_suspension' / 'lib' / 'pneumatic_suspension'
    assert {'pneumatic_model_node', 'excitation_node', 'recorder_node',
            'pneumatic-suspension'} <= {p.name for p in lib.iterdir()}
    share = tmp_path / 'install' / 'pneumatic_suspension' / 'share' / 'pneumatic_suspension'
    for installed in ('package.xml', 'config/paper_table1.yaml',
                      'config/pneumatic_model_node.yaml', 'msg_defs/interfaces.yaml'):
        assert (share / installed).is_file(), installed
    # As `ros2 run` would: the workspace sourced, the script from lib/<package>/.
    script = (f'. {tmp_path}/install/setup.sh && cd / && '
              f'{lib}/excitation_node --ros-args -p signal:=step -p step_start_s:=0.02 && '
              f'python -c "import pneumatic_suspension.config as c; '
              f'print(c.__file__); print(c.find_config_file())"')
    run = subprocess.run(['sh', '-c', script], env=env, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert 'samples published' in run.stderr
    module, config = run.stdout.split()
    assert module.startswith(str(tmp_path / 'install'))
    assert config == str(share / 'config' / 'paper_table1.yaml')
