description: >-
  The truck inspection station of inspection_station, where every truck brakes to a stop
  with its front 8 m past the sensors, stands 2-8 s with its carriage across their view,
  and pulls away: the hard case of the station's reconstruction (README, Inspection station).
duration_s: 60
site:
  layout: station
  options: {}
sensors:
  - name: upper
    model: HAP
    topic: /livox/upper
    frame_id: livox_upper
    mount: {station: upper}
  - name: lower
    model: HAP
    topic: /livox/lower
    frame_id: livox_lower
    mount: {station: lower}
weather: {spurious_return_rate: 0.002}
traffic:
  flow_veh_per_h: 120
  min_headway_s: 12.0
  speed_mph: [5, 12.4]
  entry_s_m: -40.0
  exit_s_m: 40.0
  templates: {tractor_open_top_trailer: 3, dump_truck_3axle: 1, box_truck: 1}
  stop: {s_m: 8.0, dwell_s: [2.0, 8.0]}
