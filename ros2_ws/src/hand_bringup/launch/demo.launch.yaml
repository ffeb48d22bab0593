# One phase of `make demo`: the demonstrator does a grasp in front of its simulated Kinect,
# the capture node retargets what it sees onto /hand/joint_targets (capture.launch.yaml),
# the simulated hand with the object in its palm follows (sim.launch.yaml), and a recorder
# writes every topic but the images to an MCAP bag. make demo runs it once per grasp with
# demonstrator:=false record:=false and starts those two itself, after pausing and
# resetting the sim. The sim's presenter holds the object where the grasp closes on it
# (present:=true) until make demo calls /hand/sim/release_object once the robot's grasp
# has closed; by hand: hand service call /hand/sim/release_object std_srvs/srv/Trigger
#   hand launch hand_bringup demo.launch.yaml grasp:=precision scene:=sphere subject:=out/demo/subject.yaml calibration_s:=0.0 bag:=/tmp/demo_bag
# (out/demo/subject.yaml: the demonstrator's skeleton, written by make demo)
launch:
  - arg:
      name: namespace
      default: hand
      description: the hand's namespace (hand - /hand; /left_hand for a second hand; a relative one goes under a namespace an includer pushed)
  - arg:
      name: grasp
      default: precision
      description: what the demonstrator does (cylindrical, top, lateral, prehensile, precision, pinch, open_close)
  - arg:
      name: scene
      default: sphere
      description: what lies in the robot's palm (empty, sphere, cylinder, box or a YAML file)
  - arg:
      name: subject
      default: ""
      description: the demonstrator's skeleton YAML for the capture node (empty - calibrate at start, during the demonstrator's calibration phase)
  - arg:
      name: calibration_s
      default: "6.0"
      description: the demonstrator's calibration phase before the grasp, s; 0 - none, when subject is given
  - arg:
      name: present
      default: "true"
      description: the sim holds the object in place until /hand/sim/release_object (false - loose from the start; it rolls off the open hand within a second or two)
  - arg:
      name: demonstrator
      default: "true"
      description: start the demonstrator here (make demo starts it itself, once the recorder records)
  - arg:
      name: loop
      default: "false"
      description: the demonstrator repeats the grasp (false - grasps once and holds)
  - arg:
      name: record
      default: "true"
      description: record every topic but the images to an MCAP bag
  - arg:
      name: bag
      default: ""
      description: bag directory to record to (empty - rosbag2_YYYY_MM_DD-HH_MM_SS here)
  - arg:
      name: log_level
      default: info
      description: log level of every node (debug, info, warn, error, fatal)
  # The demo's own recorder: as sim.launch.yaml's, but also without the capture's debug
  # image (config/demo_recorder.yaml; ~20 MB/s of rgb8 otherwise). First:
  # includes share launch configurations (as in ros2 launch), and sim.launch.yaml's
  # record:=false below would switch this one off too.
  - node:
      if: $(var record)
      pkg: hand_bag
      exec: recorder_node
      name: hand_bag_recorder
      namespace: $(var namespace)
      output: screen
      param:
        - from: $(find-pkg-share hand_bringup)/config/recorder.yaml
        - from: $(find-pkg-share hand_bringup)/config/demo_recorder.yaml
        - name: output
          value: $(var bag)
      ros_args: --log-level $(var log_level)
  - include:
      file: $(find-pkg-share hand_bringup)/launch/capture.launch.yaml
      arg:
        - {name: namespace, value: $(var namespace)}
        - {name: grasp, value: $(var grasp)}
        - {name: subject, value: $(var subject)}
        - {name: demonstrator, value: $(var demonstrator)}
        - {name: loop, value: $(var loop)}
        - {name: calibration_s, value: $(var calibration_s)}
        - {name: sim, value: "false"}
        - {name: log_level, value: $(var log_level)}
  - include:
      file: $(find-pkg-share hand_bringup)/launch/sim.launch.yaml
      arg:
        - {name: namespace, value: $(var namespace)}
        - {name: scene, value: $(var scene)}
        - {name: present, value: $(var present)}
        - {name: record, value: "false"}
        - {name: log_level, value: $(var log_level)}
