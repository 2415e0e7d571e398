# The vehicle layout: bridge, controller, inverse and recorder in one process, on one
# executor and the process's intra-process bus (no DDS on the loop), as ros2_control runs a
# hardware interface and its controllers in one controller manager. Copy it, set the
# channel (and your DBC, law, output), then:
#
#   mrsus_container bridge_node controller_node inverse_node recorder_node \
#       --ros-args --params-file my_car.yaml &
#   lifecycle_drive /bridge_node configure activate
#
# Measured (benchmarks/bench_bridge_loaded.py, 10 runs, both cores of a 2-core host kept
# busy, the options on): worst stale 0.90 % and p99 0.68 ms, against 3.64 % and 1.82 ms
# with the recorder in a process of its own beside the container.
# The realtime options apply to the whole process (the strongest any node asks for).
bridge_node:
  ros__parameters:
    interface: socketcan        # or slcan with channel /dev/ttyACM0
    channel: can0
    bitrate: 0                  # 0: leave the interface as `ip link` set it
    dbc_file: ''                # '' = the shipped mr_damper.dbc; give your car's
    mode: realtime
    loop_rate_hz: 1000.0
    duration_s: 0.0             # until stopped (Ctrl-C, lifecycle_drive /bridge_node shutdown)
    min_subscribers: 3          # damper/state: controller, inverse, recorder
    # the recorder's topics, so that sample 0 is recorded
    wait_for_subscribers: [body/velocity, damper/state, body/acceleration, wheel/dynamic_load,
                           sensors/body_acceleration, sensors/wheel_acceleration,
                           sensors/stroke]
    realtime_priority: 50
    lock_memory: true
controller_node:
  ros__parameters:
    law: band_skyhook
inverse_node:
  ros__parameters: {}
recorder_node:
  ros__parameters:
    output: drive.mcap
    chunk_size_kib: 64          # beside the loop: smaller chunks, shorter writes
    stop_on_complete: true      # ends once the bridge's final report and every sample are in
    topics: [body/velocity, damper/state, damper/force_request, damper/current_command,
             body/acceleration, wheel/dynamic_load, diagnostics, sensors/body_acceleration,
             sensors/wheel_acceleration, sensors/stroke]
