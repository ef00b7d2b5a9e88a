# wmds on a standard ROS 2 Jazzy install (Ubuntu 24.04, apt packages) instead of the PyPI wheels.
# Build from the repository root:  docker build -f docker/Dockerfile -t wmds .
FROM ros:jazzy

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

RUN apt-get update \
    && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-scipy python3-yaml python3-matplotlib \
        ros-jazzy-rmw-fastrtps-cpp ros-jazzy-common-interfaces \
        ros-jazzy-rosidl-default-generators ros-jazzy-domain-coordinator \
    && rm -rf /var/lib/apt/lists/*

# Bag tools that Ubuntu does not package, at the versions of requirements.lock.
COPY docker/requirements.txt /tmp/wmds-requirements.txt
RUN pip3 install --no-cache-dir --break-system-packages -r /tmp/wmds-requirements.txt

WORKDIR /opt/wmds
COPY ros_ws/src ros_ws/src
RUN source /opt/ros/jazzy/setup.bash \
    && colcon build --base-paths ros_ws/src --build-base ros_ws/build \
        --install-base ros_ws/install --cmake-args -DBUILD_TESTING=OFF \
    && rm -rf ros_ws/build ros_ws/log

COPY docker/entrypoint.sh /usr/local/bin/wmds-entrypoint
ENV RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# Every process in the image, `ros2 run` nodes included, gets the launcher's Fast DDS profile:
# the 20 ms heartbeat and user data over UDP (docs/node-graph.md#start-and-transport).
ENV FASTRTPS_DEFAULT_PROFILES_FILE=/opt/wmds/ros_ws/install/wmds_bringup/share/wmds_bringup/config/fastdds_profiles.xml
ENTRYPOINT ["/usr/local/bin/wmds-entrypoint"]
CMD ["ros2", "run", "wmds_bringup", "wmds", "doctor"]
