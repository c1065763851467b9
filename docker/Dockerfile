# The SAR stack on a regular ROS 2 Jazzy install (Ubuntu 24.04): plain `colcon build`.
#   docker build -f docker/Dockerfile -t sar .
#   docker run --rm -it sar ./sar run
FROM ros:jazzy

RUN apt-get update && apt-get install -y --no-install-recommends \
      python3-pip python3-venv python3-numpy python3-scipy python3-opencv python3-yaml \
      python3-pytest ros-jazzy-common-interfaces ros-jazzy-rosgraph-msgs \
      ros-jazzy-ament-cmake-python ros-jazzy-rosidl-default-generators \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /sar
COPY . /sar
# The ROS build itself needs nothing beyond apt; the bag tools come from PyPI.
RUN pip3 install --break-system-packages mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9 \
    && . /opt/ros/jazzy/setup.sh \
    && cd sar_ws && colcon build --symlink-install

# `./sar` finds /opt/ros/jazzy and uses it instead of the PyPI wheels.
CMD ["bash", "-c", "./sar run"]
