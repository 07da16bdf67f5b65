# Size limits for oversize alarms (lidar_fhwa/core/size_limits.py), one profile per
# jurisdiction, in metres; a dimension left out (or null) is not limited by that profile.
# Source: ../shared/FHWA.md, "Size limits for over-dimension alarms". The carriage is what the
# station measures, so a limit on a whole vehicle or combination cannot be checked here and is
# listed in a comment only.
profiles:
  us_federal:
    width_m: 2.59        # 102 in
    # height: none federal; each state sets its own (see california).
    # length: none. The federal 48 ft (14.63 m) is the semitrailer length states must allow
    # at least, not a maximum: most allow 53 ft, and a 53 ft van is legal. Twins: 28 ft each
    # (8.53 m), not told apart here. Whole-vehicle length: no federal limit.
  california:
    width_m: 2.6
    height_m: 4.27       # 14 ft
    length_m: 16.15      # 53 ft semitrailer (with the 40 ft kingpin-to-rear-axle rule, which
                         # the station does not measure). Single vehicle 40 ft (12.19 m) and
                         # combination 65 ft (19.81 m) limit whole vehicles, not carriages.
  china_gb1589_2016:     # from a secondary source (FHWA.md: verify against the standard)
    width_m: 2.55        # 2.6 m for refrigerated bodies; the station cannot tell them apart
    height_m: 4.0
    length_m: 13.75      # box semitrailer; combination 18.1 m (whole vehicle)
  eu:                    # reference values
    width_m: 2.55        # 2.6 m for refrigerated bodies, as above
    height_m: 4.0
    # length: FHWA.md gives only whole-vehicle limits (articulated 16.5 m, road train
    # 18.75 m) and no carriage length, so none is set here.
