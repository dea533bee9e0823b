# The bridge's config in the tests: the rosbridge test server's topics (a stock Baxter plus a
# ceiling RGB-D camera). rosbridge_url is set on the command line (the server's free port).
rosbridge_url: ws://127.0.0.1:9090
topics:
  say: /robot/say
cameras:
  - name: head
    image_topic: /cameras/head_camera/image
    info_topic: /cameras/head_camera/camera_info
    resize: [320, 240]
    pose: {position: [0.18839, 0.0, 0.74968], orientation: [-0.54286, 0.54286, -0.4531, 0.4531]}
    follow_head_pan: true   # the pose above is at head_pan 0; it turns with the head
  - name: ceiling
    image_topic: /ceiling_camera/rgb/image_raw/compressed
    image_type: sensor_msgs/CompressedImage
    info_topic: /ceiling_camera/rgb/camera_info
    depth_topic: /ceiling_camera/depth_registered/image_raw
    pose: {position: [0.65, -0.1, 1.2], orientation: [1.0, 0.0, 0.0, 0.0]}
