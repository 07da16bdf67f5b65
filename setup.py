from glob import glob

from setuptools import find_packages, setup

package_name = 'lidar_fhwa'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(include=['lidar_fhwa', 'lidar_fhwa.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch_scripts', glob('launch_scripts/*.yaml')),
        ('share/' + package_name + '/models', glob('models/*.safetensors')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='lidar_fhwa developers',
    maintainer_email='lidar-fhwa@example.org',
    description='Roadside LiDAR traffic graph with FHWA-CA classification.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'classification = lidar_fhwa.nodes.classification:main',
            'inspection = lidar_fhwa.nodes.inspection:main',
            'ingest = lidar_fhwa.nodes.ingest:main',
            'reconstruction = lidar_fhwa.nodes.reconstruction:main',
            'recorder = lidar_fhwa.nodes.recorder:main',
            'segmentation = lidar_fhwa.nodes.segmentation:main',
            'tracking = lidar_fhwa.nodes.tracking:main',
        ],
    },
)
