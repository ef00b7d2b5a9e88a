from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

package_name = 'wmds_bringup'
here = Path(__file__).resolve().parent
# One executable per node module, so adding a node never means editing this file.
node_scripts = [
    f'{path.stem} = {package_name}.nodes.{path.stem}:main'
    for path in sorted((here / package_name / 'nodes').glob('*.py'))
    if not path.name.startswith('_')
]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/config/systems', glob('config/systems/*.yaml')),
        ('share/' + package_name + '/nodesets', glob('nodesets/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='wmds maintainers',
    maintainer_email='maintainers@wmds.dev',
    description=(here / 'package.xml').read_text().split('<description>')[1].split('<')[0],
    license='Apache-2.0',
    entry_points={'console_scripts': [*node_scripts, 'wmds = wmds_bringup.cli:main']},
)
