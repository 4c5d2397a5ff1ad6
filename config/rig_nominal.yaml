# Nominal description of the rig, used by the capture sequencer to plan the grid (DESIGN.md §2).
# Data-sheet values and rough mounting only: never the truth (config/sim_world.yaml is the truth
# the simulation uses; the sequencer does not read it). Units: metres unless a key's name says
# otherwise (_mm, _um, _deg, _px). Rotations are rpy_deg = [roll about x, pitch about y, yaw about z]
# in degrees, composed R = Rz(yaw) · Ry(pitch) · Rx(roll) (the ROS convention).

cameras:                          # one entry per camera node; the key is the node's namespace (/cam0/...)
  cam0:
    image_width: 1920             # image size, pixels
    image_height: 1080
    focal_length_mm: 3.6          # lens focal length from the data sheet
    pixel_size_um: 3.0            # sensor pixel pitch from the data sheet (square pixels)
    trigger: true                 # true: the node serves /cam0/capture; false: free-running, the
                                  # sequencer takes the first frame stamped after the settle stamp
    # trigger_service: /cam0/trigger  # with trigger: false, a vendor driver's std_srvs/Trigger service
    #                               # fired before that wait (or trigger_topic: a std_msgs/Empty topic)
    T_platform_camera:            # rough pose of the optical frame on the platform (maps camera -> platform)
      translation_m: [0.0, 0.0, 0.0]
      rpy_deg: [0.0, 0.0, 0.0]    # cam0 looks along the platform's +Z
  cam1:
    image_width: 1920
    image_height: 1080
    focal_length_mm: 3.6
    pixel_size_um: 3.0
    trigger: true
    T_platform_camera:
      translation_m: [-0.088, -0.0005, -0.019]   # about (-88, -0.5, -19) mm from cam0 (the paper's rig)
      rpy_deg: [0.0, 31.0, 0.0]                  # turned about 31 deg about its y axis

board:
  inner_corners: [9, 6]           # inner corners: columns (along board x), rows (along board y)
  square_size_m: 0.05             # side of one square
  placements:                     # board placements, one plan segment each, swept in this order
    - name: board0                # placement name, recorded with every capture
      distance_m: 0.9             # board centre on the base +Z axis at this distance, board axes
                                  # parallel to the base axes (x right, y down, facing the rig);
                                  # alternatively give pose: {translation_m: [...], rpy_deg: [...]}
                                  # = T_base_board of the board's corner (0, 0)
      prompt: ""                  # message shown to the operator before this segment ("" = none;
                                  # the first segment never pauses)

turntable:
  soft_limits_deg:                # the driver's soft limits; planned poses stay inside them
    outer: [-90.0, 90.0]          # outer axis (about base Y), [min, max] (config/turntable.yaml: joints.outer)
    inner: [-60.0, 60.0]          # inner axis (about platform X), [min, max] (config/turntable.yaml: joints.inner)
  step_deg: 3.0                   # lattice step of both axes

planning:
  paper_grid: [4, 4]              # paper plan: poses per camera along [outer, inner]
  margin_px: 60.0                 # every inner corner must lie this far inside the image (nominal model) for a
                                  # pose to count; absorbs the nominal model's errors (focal length, mount)
  coverage_cells: [8, 6]          # coverage check: image split into [columns, rows] cells; each must
                                  # receive at least one observed corner
  coverage_select: all            # coverage plan: "all" = every valid lattice pose in the reachable range
                                  # (best accuracy), "greedy" = fewest poses that still cover every cell
  search_range_deg: 60.0          # coverage plan: lattice searched up to this far from the centred pose
