# hatchd configuration. Every key is shown with its default; units are in the key names
# (m, deg, ms, s, hz, bytes). Unknown keys, wrong types and out-of-range values stop start-up
# with the key and its line, and so does a key given twice. Booleans are true or false (not yes
# or on); numbers are written plain (a quoted '20' is text). `hatchd check-config --config FILE`
# prints what was resolved.
# Frames and angles: docs/frames.md (P: x, y horizontal, z down; angles in degrees).

lidar:
  transport: tcp            # tcp: connect to the M8 (it serves TCP 4141); udp: receive datagrams
  host: 127.0.0.1           # the M8's address (tcp)
  port: 4141                # the M8's data port (tcp), or the port to receive on (udp.port wins)
  connect_timeout_ms: 2000  # resolve + connect must finish within this
  silence_timeout_ms: 1000  # no byte for this long: drop the connection and reconnect
  backoff_initial_ms: 100   # first wait before reconnecting; doubles after each failure
  backoff_max_ms: 5000      # longest wait between reconnects
  receive_buffer_bytes: 0   # SO_RCVBUF of the TCP socket; 0 keeps the kernel default
  udp:
    bind: 0.0.0.0           # address to receive M8 datagrams on
    port: 4141
    receive_buffer_bytes: 4194304  # SO_RCVBUF wanted; a kernel clamp is logged at start-up
  returns: "0"              # "0" (strongest, the M8 default), "1" (first), "2" (last) or all
  min_range_m: 0.0          # returns outside [min, max] are dropped (inclusive)
  max_range_m: 500.0
  # The unit's own beam elevations in packet order (index 0 lowest), degrees. Default: the
  # vendor table (docs/m8-wire.md "Geometry"), −0.318505 … +0.0557982 rad, i.e. about:
  # vertical_angles_deg: [-18.249, -15.424, -12.491, -9.465, -6.360, -3.197, 0.0, 3.197]
  mount:                    # how the M8 sits on the tilt platform: R_TL, t_TL (docs/frames.md)
    xyz_m: [0.0, 0.0, 0.0]  # M8 measurement centre in T, metres
    rpy_deg: [0.0, 90.0, 0.0]  # R = Rz(yaw)·Ry(pitch)·Rx(roll); [0, 90, 0] = the swipe mount
    sigma_deg: 0.0          # how well rpy_deg is known (1 σ, each angle), from the survey: it
                            # moves every corner by depth · angle, which no scan of a hatch can
                            # see, so it goes into each corner's σ (result.calibration_sigma_m);
                            # 0 = exact. `hatchd calibrate --mount` measures rpy_deg on a level
                            # surface and suggests a σ (docs/beyond-paper.md "Mount calibration")

pt:
  link: tcp                 # tcp (Modbus/TCP) or rtu (Modbus RTU on a serial line)
  tcp:
    host: 127.0.0.1
    port: 502
  rtu:
    device: /dev/ttyUSB0
    baud: 19200
    parity: N               # N, E or O
    data_bits: 8
    stop_bits: 1
    rs485: false            # kernel RS-485 direction control (TIOCSRS485)
  unit_id: 1                # Modbus unit (slave) id; RTU 1..247
  poll_rate_hz: 50.0        # absolute-time pacing; an overrun skips a poll, never bursts
  response_timeout_ms: 100  # covers the whole reply
  max_consecutive_timeouts: 3  # then close and reconnect (with backoff)
  reconnect_min_ms: 50
  reconnect_max_ms: 500
  stale_after_ms: 200       # no sample for this long: the PT link is stale, firings wait then drop
  frozen_polls: 10          # angles unchanged for this many polls while moving: frozen
  latency_ms: 0.0           # L: the reported angle was true L before the sample time (docs/frames.md)
  latency_sigma_ms: 0.0     # how well L is known (1 σ; hatchd calibrate's ±): at the sweep's
                            # speed it is a scan-angle σ in each corner's σ; 0 = exact
  max_gap_ms: 100           # never interpolate across a longer gap between samples
  max_extrapolation_ms: 30  # at most this far past the newest sample, flagged
  pan_max_speed_deg_s: 60.0   # faster jumps between samples are rejected as impossible
  tilt_max_speed_deg_s: 60.0
  tilt_range_deg: [-90.0, 90.0]  # tilt readings outside are rejected
  tilt_axis_offset_m: [0.0, 0.0, 0.0]  # t_BT: tilt axis relative to the pan axis, in B
  position_tolerance_deg: 0.1  # a commanded pose counts as reached this close
  travel_speed_deg_s: 20.0  # speed to move to the sweep start
  use_in_position_bit: true
  registers:
    max_read_registers: 125 # per FC03/FC04 request (Modbus limit)
    max_gap_registers: 16   # reads merge across holes up to this size
    # signals: replaces the whole default map when given. Each signal: table (holding, input,
    # coil, discrete), address (0-based PDU address), type (int16, uint16, int32, uint32,
    # float32), word_order / byte_order (big, little: ABCD = big/big, CDAB = little words),
    # scale and offset_deg (deg = scale·raw + offset), invert, wrap_deg [min, max) for a
    # continuous pan axis, limits_deg [min, max] (required for targets and speeds; deg/s for speeds), and for
    # status bits: bit (0..15) and active_high. platform_x, platform_y, platform_z (optional)
    # are the platform position in W for world.platform.source modbus, in metres: scale (m per
    # count), offset_m, invert; no wrap, no limits; read with every poll from the same server.
    # The default map is this one:
    signals:
      pan_pos:     {table: holding, address: 0, type: int32, scale: 0.01, wrap_deg: [0.0, 360.0]}
      tilt_pos:    {table: holding, address: 2, type: int32, scale: 0.01}
      moving:      {table: holding, address: 4, type: uint16, bit: 0}
      in_position: {table: holding, address: 4, type: uint16, bit: 1}
      fault:       {table: holding, address: 4, type: uint16, bit: 2}
      pan_target:  {table: holding, address: 10, type: int32, scale: 0.01, limits_deg: [0.0, 359.99]}
      tilt_target: {table: holding, address: 12, type: int32, scale: 0.01, limits_deg: [-60.0, 60.0]}
      pan_speed:   {table: holding, address: 14, type: uint16, scale: 0.01, limits_deg: [0.1, 30.0]}
      tilt_speed:  {table: holding, address: 15, type: uint16, scale: 0.01, limits_deg: [0.1, 30.0]}

scan:
  mode: swipe               # swipe: tilt sweeps (the paper's choice, §6.1.2); circular: pan sweeps
  trigger: auto             # auto: sweep continuously; command: sweep on a JSON "scan" request
  from_deg: -5.0            # sweep start and end on the scan axis
  to_deg: 40.0
  speed_deg_s: 8.0          # the paper's tilt rate; sweeps much faster or slower are travel
  speed_tolerance: 0.5      # ... outside (1 ± this) × speed_deg_s
  hold_deg: 0.0             # the other axis during a sweep (pan for swipe)
  pause_s: 0.0              # wait between sweeps in auto mode
  bidirectional: false      # true: from→to then to→from, no return leg (shows PT latency)
  min_sweep_deg: 10.0       # a shorter monotonic sweep is reported, not evaluated
  start_speed_deg_s: 1.0    # faster (confirm_samples in a row) opens a scan
  stop_speed_deg_s: 0.3     # slower (confirm_samples in a row), or a reversal, closes it
  confirm_samples: 2
  max_scan_s: 120.0
  max_sample_gap_s: 0.5     # PT silence this long closes an open scan as incomplete
  # The loss policy: lost M8 data (a capture's missing TCP segment, UDP datagrams, firings
  # without a PT angle) costs only the firings lost. A scan is evaluated unless either limit is
  # passed; each cycle's "loss" says what was lost (docs/cycle-object.md). Defaults from
  # tools/measure-loss.py (docs/beyond-paper.md "The loss policy").
  max_lost_fraction: 0.2    # lost / (received + lost) firings of the scan, [0, 1]
  max_hole_deg: 2.0         # widest stretch of the sweep with no firing, degrees of the scan axis
  # park_deg: [0.0, -5.0]   # [pan, tilt] where "stop" (JSON, or the PLC's stop bit) sends the PT;
                            # unset: the sweep's start (from_deg, with hold_deg on the other axis)

geofence:                   # Eq. (1), P frame; required: the volume the hatch can be in
  x_m: [-20.0, 20.0]
  y_m: [-15.0, 15.0]
  z_m: [20.0, 36.0]         # depths below the PT (z points down)

hatch:                      # the pipeline (paper §5); defaults are the paper's where it gives them
  cell_size_m: 0.05         # c
  blur_cells: 1             # b_b: blur of B^x along x and B^y along y, ± cells
  gap_cells: 3              # b_v: empty cells a pillar run may bridge
  wall_depth_m: 0.5         # b_e: minimum vertical extent of a wall pillar
  shallow_wall_depth_m: 0.3 # when the walls reaching b_e give no hatch (cargo within b_e of the
                            # coaming), the search again on pillars reaching this; 0, or not a
                            # whole cell below b_e: off; only with acceptance.check_tops
  hough_half_range_deg: 5.0 # δ: Hough θ window half-width around the axes, in (0, 45)
  theta_step_rad: 0.002     # Hough θ resolution
  min_edge_length_x_m: 5.0  # shortest accepted segment of y_min / y_max (lines along x)
  min_edge_length_y_m: 5.0  # ... of x_min / x_max; a rail car's 2.9 m end wants ~2.0
  max_edge_gap_m: 0.5       # longest gap a segment may bridge along its line
  max_length_x_m: 40.0      # upper bounds of the hatch size (Assumption 5); larger: not found
  max_width_y_m: 30.0
  min_length_x_m: 1.0       # lower bounds: a smaller outline is cargo or a stiffener, not the
  min_width_y_m: 1.0        # opening (set a little below the smallest carrier served)
  hough_min_fill: 0.3       # a Hough cell becomes a candidate at fill · min length / c votes
  nms_theta_bins: 3         # non-maximum suppression half-window, θ bins
  nms_rho_cells: 1          # ... and ρ cells
  max_candidates: 64        # peaks checked per family at scan end
  suppress_duplicate_lines: true  # false: the paper's plain nearest-line rule
  edge_method: refined      # nearest: the paper's Eq. (7) line as is; refined: that line fitted
                            # to its own pixels (sub-cell, with an uncertainty σ per edge)
  refine_band_cells: 3      # ± cells around the chosen line the refinement reads [1, 16]
  safety_margin_m: 0.10     # corners_safe_p: every edge moved inward by this [0, 5] m ...
  margin_sigma_factor: 2.0  # ... plus this many σ of the edge [0, 10]
  track_window: true        # a confident track narrows the next scan's line search to its walls
                            # (full search again in the same cycle when that finds no hatch)
  known_length_x_m: 0.0     # the hatch size from the drawings, for the exactly-full-hatch fit
  known_width_y_m: 0.0      # before a track has one (0 × 0: not known)
  full_hatch_every_cycle: false  # evaluation: run that fit beside every cycle ("used": false)
  rectangle_fit: true       # refined: the four walls share one orientation, each weighted by how
                            # well its pixels and length fix it (a short wall no longer tilts it)
  wall_straightness_m: 0.01 # how far a wall departs from a line over its segment [0, 1] m
  track_cycles: true        # track the hatch across cycles; false: every scan on its own (the
                            # paper's method), "result" is then the scan's own measurement
  acceptance:               # a wall partly hidden is accepted where a confident track, or the
                            # drawings' size with the opposite wall, expects it; the minimum
                            # edge lengths above stay for the first cycle and a lost track
    enabled: true
    min_expected_fraction: 0.2  # the segment covers at least this part of the wall's length
    min_segment_m: 0.6      # ... and is at least this long
    min_confidence: 0.5     # the track's confidence needed to expect anything
    gate_sigmas: 4.0        # the segment within max(gate_floor_m, this × σ) of the expected wall
    gate_floor_m: 0.10
    gate_floor_theta_deg: 0.5  # and turned from it by at most max(this, 4 σ_θ) + c / its length
    check_tops: true        # the wall-top check: a coaming is level, so a chosen wall topping out
    top_tolerance_m: 0.3    # more than this from the other walls (a surround's face, a cargo
                            # ridge) is refused, and a line that does top out there, parallel to
                            # its opposite wall (within gate_floor_theta_deg + 2 b_b c (1/L1 +
                            # 1/L2), L the two segments), over min_expected_fraction of the span,
                            # is taken
    last_wall_fraction: 0.1 # ... or over this much, when the other three walls are level there
    max_overrun_m: 1.0      # ... but not when both walls across it run on past it by more than
                            # this: a coaming's walls end at its corners, so it is cargo inside
  memory_budget_mib: 64.0   # grids + images + accumulators; larger configs are refused

result:                     # when the cycle's answer ("result") is valid for the PLC to act on
  max_corner_sigma_m: 0.05  # any corner's σ above this: not valid
  max_carried_cycles: 3     # a wall not seen for more cycles than this: not valid
  max_size_jump_m: 0.3      # a new track this much off a confident one's size: not valid then
  allow_inferred: false     # true: a wall never seen, placed from the drawings' size, counts

world:
  yaw_deg: 0.0              # ψ_W: W is P turned by this about z
  platform:
    source: static          # static (xyz_m below), json (set_platform requests) or modbus
                            # (pt.registers platform_x/y[/z], read with the PT's polls)
    xyz_m: [0.0, 0.0, 0.0]  # where the carrier has put the PT, in W (modbus: z when no platform_z)
    # modbus only:
    max_age_s: 1.0          # newest reading older than this at a scan's end: corners_w null
    max_motion_m: 0.05      # the platform moved more during a scan: the cycle is not found
    max_speed_m_s: 10.0     # a reading implying a faster move is refused as a bad value

server:                     # newline-delimited JSON over TCP for the PLC gateway
  enabled: true
  bind: 127.0.0.1           # an IP literal; loopback only: docs/deployment.md "Exposing the socket"
  port: 4242
  max_clients: 16           # anonymous clients, [1, 1024]
  max_control_clients: 2    # more slots, only for clients that showed the control token, [1, 16]
  max_line_bytes: 65536     # a longer request line gets an error and is discarded, [256, 16 MiB]
  client_queue_lines: 256   # a subscriber further behind than this is dropped, [1, 4096]
  history_cycles: 100       # cycles kept for "history" and "latest", [1, 2000]
  control_token: ""         # when set, scan, set_platform, stop, inhibit, resume, debug_images
                            # must carry it (and a client showing it gets a control slot)
  max_requests_per_s: 50.0  # per client; more are refused with an error, (0, 10000]
  first_request_timeout_s: 10.0  # no complete request this long after connecting: closed
  idle_timeout_s: 300.0     # nothing received this long (a blank line counts; a subscriber is
                            # kept alive by its cycles): closed
  tcp_keepalive_s: 30.0     # TCP keepalive probes after this much silence; 0 = off
  auth_log_interval_s: 10.0 # refused tokens are logged at most once per interval

plc:                        # the PLC's Modbus/TCP register block (docs/plc.md)
  modbus:
    enabled: false          # true: serve the register map of docs/plc.md
    bind: 127.0.0.1         # an IP literal; loopback unless exposed on purpose
    port: 1502              # 502 needs CAP_NET_BIND_SERVICE (docs/plc.md "Port 502")
    unit_id: 1              # [1, 255]; requests for another unit get exception 0x0B
    word_order: big         # 32-bit values: big = high word first (ABCD), little = CDAB
    allow_control: false    # true: the PLC may write the control block (scan, stop, inhibit, ack)
    max_clients: 8          # [1, 64]; more connections are closed at once
    idle_timeout_s: 60.0    # a client silent this long is closed
    frame_timeout_s: 1.0    # a request begun must be complete within this

http:                       # the commissioning page and /metrics (docs/deployment.md, "The commissioning page")
  enabled: false            # true: serve the page, its live events, /metrics and the actions
  bind: 127.0.0.1           # an IP literal; loopback: reach it through an SSH tunnel
  port: 8080                # 0 = any free port (tests)
  static_dir: ""            # the page's files; "" = <prefix>/share/hatchd/web beside hatchd
  control_token: ""         # the buttons (scan, stop, save ring) need it; "" = the server's
                            # control_token (then at least 8 characters); neither: refused
  allowed_host_names: []    # Host headers accepted besides IP literals and localhost
  max_connections: 32       # [1, 4096]; more are answered 503 and closed
  max_event_clients: 8      # of max_connections: live event streams, [1, 4096]
  max_header_bytes: 8192    # a longer request head gets 431, [512, 1 MiB]
  max_body_bytes: 4096      # a longer action body gets 413, [0, 1 MiB]
  request_timeout_s: 10.0   # a request not complete in this time is closed, [0.001, 3600]
  write_timeout_s: 10.0     # a response or event that cannot leave in this time: closed
  event_queue_bytes: 2097152  # queued for one event client; more and it is dropped
  event_keepalive_s: 15.0   # a comment line on idle event streams
  max_static_bytes: 4194304 # the static folder in total, [1, 64 MiB]
  view:                     # the drawing of each scan, built after the cycle went out
    max_top_pixels: 40000   # the top view is decimated to at most this many pixels
    max_side_pixels: 16000  # each side view likewise
    max_image_pixels: 500000  # PM^x and PM^y, OR-decimated beyond this
    max_bytes: 102400       # the whole view stays under this (decimated further until it does)

record:
  ring:                     # black-box recording in the service (docs/deployment.md, "The recording ring")
    enabled: false          # true: keep the last minutes as hatchd record writes them
    dir: /var/lib/hatchd/ring  # segments in <dir>/ring/, saved sets in <dir>/saved/<name>/
    max_minutes: 10.0       # keep at most the last this many minutes, [0.01, 1440]
    max_mib: 4096.0         # ... in at most this much disk (the M8 alone writes ~7.5 MiB/s)
    segment_mib: 16.0       # one pcapng segment at most this large, [1, 1024]
    saved_max_mib: 8192.0   # all saved sets together: older automatic sets make room, then
                            # a save beyond it is refused
    save_on_not_found: false  # a cycle not found saves the ring (trigger_after_s later)
    save_on_fault: true     # a fault (a link lost, sweeps failing) saves the ring
    trigger_after_s: 10.0   # recording goes on this long after a trigger, then saves, [0, 600]
    trigger_min_interval_s: 300.0  # triggers closer than this are counted, not saved

log:
  level: info               # trace, debug, info, warn, error
  sink: stderr              # stderr, or journal (systemd)
  warn_interval_s: 10.0     # the same warning at most once per interval
  debug_images: false       # true: PM^x/PM^y/Hough PNGs and the PLY cloud of G every cycle
  debug_dir: ""             # where they go (e.g. /var/lib/hatchd/debug); "" = none, and the
                            # JSON command debug_images is then unavailable
