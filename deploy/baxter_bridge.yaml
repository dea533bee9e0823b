# baxter_bridge on a real Baxter (SDK 1.2, ROS 1). See docs/real-baxter.md.
# Every field is optional; the defaults (services/baxter_bridge/config.py) are a stock Baxter's.
rosbridge_url: ws://baxter-workstation.local:9090   # rosbridge_websocket on the robot's workstation
tick_period: 1.0          # s: one cognitive step; the bridge publishes `clock` (realtime) at this period
watchdog_timeout: 5.0     # s without cmd/joints/<limb>: the limb holds its position (logged)
enable_on_start: true     # /robot/set_super_enable true once rosbridge is connected
disable_on_stop: true     # safe-stop on SIGTERM/Ctrl-C: hold position, then set_super_enable false
calibrate_grippers: true  # "calibrate" a gripper that reports calibrated=0
topics:
  say: /motive/say        # std_msgs/String: cmd/say text goes here (e.g. a speech node)
cameras:
  - name: head            # Baxter's head camera (open it: baxter_tools camera_control.py -o head_camera)
    image_topic: /cameras/head_camera/image/compressed
    image_type: sensor_msgs/CompressedImage
    info_topic: /cameras/head_camera/camera_info
    resize: [320, 240]
    # optical frame in the base frame at head_pan 0 (the URDF's head camera; check yours)
    pose: {position: [0.18839, 0.0, 0.74968], orientation: [-0.54286, 0.54286, -0.4531, 0.4531]}
    follow_head_pan: true   # the pose above is at head_pan 0; it turns with the head
  - name: ceiling         # an RGB-D camera above the table (e.g. openni2_launch, depth registered)
    image_topic: /camera/rgb/image_raw/compressed
    image_type: sensor_msgs/CompressedImage
    info_topic: /camera/rgb/camera_info
    depth_topic: /camera/depth_registered/image_raw   # 16UC1 mm or 32FC1 m
    resize: [320, 240]
    # looking straight down (optical z = base -z), 1 m above the base frame origin level (measure yours)
    pose: {position: [0.65, -0.1, 1.0], orientation: [1.0, 0.0, 0.0, 0.0]}
