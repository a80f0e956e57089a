# hatchd configuration. Every key is shown with its default; units are in the key names
# (m, deg, ms, s, hz, bytes). Unknown keys, wrong types and out-of-range values stop start-up
# with the key and its line. `hatchd check-config --config FILE` prints what was resolved.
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
  # vendor table (docs/m8-wire.md), −0.318505 … +0.0557982 rad, i.e. about:
  # vertical_angles_deg: [-18.249, -15.424, -12.491, -9.465, -6.360, -3.197, 0.0, 3.197]
  mount:                    # how the M8 sits on the tilt platform: R_TL, t_TL (docs/frames.md)
    xyz_m: [0.0, 0.0, 0.0]  # M8 measurement centre in T, metres
    rpy_deg: [0.0, 90.0, 0.0]  # R = Rz(yaw)·Ry(pitch)·Rx(roll); [0, 90, 0] = the swipe mount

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
  latency_ms: 0.0           # L: the angle was true L before the sample time (docs/frames.md)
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
    # status bits: bit (0..15) and active_high. The default map is this one:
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
  min_sweep_deg: 10.0       # a shorter monotonic sweep is reported, not evaluated
  start_speed_deg_s: 1.0    # faster (confirm_samples in a row) opens a scan
  stop_speed_deg_s: 0.3     # slower (confirm_samples in a row), or a reversal, closes it
  confirm_samples: 2
  max_scan_s: 120.0
  max_sample_gap_s: 0.5     # PT silence this long closes an open scan as incomplete

geofence:                   # Eq. (1), P frame; required: the volume the hatch can be in
  x_m: [-20.0, 20.0]
  y_m: [-15.0, 15.0]
  z_m: [20.0, 36.0]         # depths below the PT (z points down)

hatch:                      # the pipeline (paper §5); defaults are the paper's where it gives them
  cell_size_m: 0.05         # c
  blur_cells: 1             # b_b: blur of B^x along x and B^y along y, ± cells
  gap_cells: 3              # b_v: empty cells a pillar run may bridge
  wall_depth_m: 0.5         # b_e: minimum vertical extent of a wall pillar
  hough_half_range_deg: 5.0 # δ: Hough θ window half-width around the axes, in (0, 45)
  theta_step_rad: 0.002     # Hough θ resolution
  min_edge_length_x_m: 5.0  # shortest accepted segment of y_min / y_max (lines along x)
  min_edge_length_y_m: 5.0  # ... of x_min / x_max; a rail car's 2.9 m end wants ~2.0
  max_edge_gap_m: 0.5       # longest gap a segment may bridge along its line
  max_length_x_m: 40.0      # upper bounds of the hatch size (Assumption 5); larger: not found
  max_width_y_m: 30.0
  hough_min_fill: 0.3       # a Hough cell becomes a candidate at fill · min length / c votes
  nms_theta_bins: 3         # non-maximum suppression half-window, θ bins
  nms_rho_cells: 1          # ... and ρ cells
  max_candidates: 64        # peaks checked per family at scan end
  suppress_duplicate_lines: true  # false: the paper's plain nearest-line rule
  memory_budget_mib: 64.0   # grids + images + accumulators; larger configs are refused

world:
  yaw_deg: 0.0              # ψ_W: W is P turned by this about z
  platform:
    source: static          # static (xyz_m below) or json (set_platform requests)
    xyz_m: [0.0, 0.0, 0.0]  # where the carrier has put the PT, in W

server:                     # newline-delimited JSON over TCP for the PLC gateway
  enabled: true
  bind: 127.0.0.1           # loopback only by default; see README "Exposing the socket"
  port: 4242
  max_clients: 16
  max_line_bytes: 65536     # a longer request line gets an error and is discarded
  client_queue_lines: 256   # a subscriber further behind than this is dropped
  history_cycles: 100       # cycles kept for "history" and "latest"
  control_token: ""         # when set, "scan" and "set_platform" must carry it
  max_requests_per_s: 50.0  # per client; more are refused with an error

log:
  level: info               # trace, debug, info, warn, error
  sink: stderr              # stderr, or journal (systemd)
  warn_interval_s: 10.0     # the same warning at most once per interval
