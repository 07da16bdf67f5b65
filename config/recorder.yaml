# recorder: where per-vehicle records and the report go.
/**:
  ros__parameters:
    records_path: out/records.jsonl   # JSON lines, fsync'd as each result arrives
    report_path: out/report.json
    drain_s: 1.0                      # on stop: time for results still in flight
