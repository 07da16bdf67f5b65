# classification: a vehicle model's FHWA-CA class and axles (lidar_fhwa/core/classification.py).
# Every field of ClassificationConfig is a parameter of the same name (axles.contact_m ...);
# one left out here keeps the core's default.
/**:
  ros__parameters:
    rules_path: ""                 # class rule table (YAML); "" = config/class_rules.yaml
    model_path: shipped            # bagging DNN (safetensors); shipped =
                                   # models/fhwa_bagging.safetensors; "" = the rules alone
    min_dnn_score: 0.9             # the DNN decides when its best class scores this ...
    max_feature_z: 6.0             # ... and its size and axle features lie within this
                                   # many training deviations; else the rules decide
    # Wheels in the model's lower envelope (lidar_fhwa/core/axles.py):
    axles:
      bin_m: 0.05                  # envelope bins along the vehicle [m]
      contact_m: 0.15              # a wheel's lowest points below this: it touched the road [m]
      max_floor_m: 0.3             # a higher valley up to this is a wheel not seen to its bottom
      floor_band_m: 0.25           # ... if its floor (within this of its bottom) [m] ...
      floor_width_m: [0.5, 1.2]    # ... is as long as a tyre's chord [m]
      gap_m: 0.1                   # upward spikes this short are filled in a floor [m]
      min_prominence_m: 0.15       # the envelope rises this much on both sides of a wheel
      min_width_m: 0.05            # ... and stays down this long [m]
      min_spacing_m: 0.7           # wheels with axles closer than this are one [m]
      contact_band_m: 0.12         # a wheel touches the road within this of its lowest [m]
      contact_half_m: 0.45         # ... up to this far each way from its valley [m]
      dual_width_m: 0.3            # near-side contact wider across than this: dual tyres [m]
      max_face_floor_m: 0.45       # a valley higher still, up to this, is a wheel where the
                                   # near side above it is a tyre's face [m]:
      max_face_run_m: 1.5          # ... as is a lower floor, no chord, up to this long [m]:
      tyre_radius_m: 0.53          # a disc this big standing on the road [m] ...
      tyre_margin_m: 0.05          # ... its points within the radius plus this [m] ...
      side_band_m: 0.1             # ... of the near side, within this of its outermost [m]
      max_outside_share: 0.05      # ... at most this share around it outside the disc
      min_face_fill: 0.55          # ... and at least this share of its 0.1 m cells filled
    frame_id: road                 # frame of the class labels on /lidar_fhwa/markers
    status_period_s: 1.0
    drain_s: 1.0                   # on stop: classify what arrives until none has for this long
