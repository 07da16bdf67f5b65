# FHWA-CA classes from axles and size (lidar_fhwa/core/class_rules.py): the first rule that
# matches gives the class; a vehicle no rule matches is CLASS_UNKNOWN (0).
#
# Built from the class definitions and the tandem rule of ../shared/FHWA.md, with size
# ranges from typical dimensions; not a state's validated table (no public one could be
# read here). A state drops in its own: `classification.rules_path:=/path/to/table.yaml`.
#
# Fields of a rule (all but class optional; ranges are [min, max], both ends included):
#   class        FHWA-CA class 1..14
#   axles        axle count, or [min, max]
#   groups       axle-group sizes front to rear; axles at most tandem_max_m apart are a group
#   spacings_m   one [min, max] per axle spacing, front to rear [m]
#   gaps_m       one [min, max] per gap between groups, front to rear [m]
#   length_m, width_m, height_m   the model's size [m]
#   lead_height_m  height of the model ahead of its second axle [m]: the towing vehicle
tandem_max_m: 2.44              # 96 in: federal and California tandem definition

rules:
  # Two axles: motorcycle, car, light truck, bus, 6-tyre single unit.
  - {class: 1, name: motorcycle, axles: 2, spacings_m: [[0.8, 1.9]], width_m: [0.0, 1.3]}
  - {class: 2, name: passenger car, axles: 2, spacings_m: [[1.9, 3.3]],
     height_m: [0.0, 1.62]}
  - {class: 3, name: "pickup, van or SUV", axles: 2, spacings_m: [[1.9, 4.3]],
     length_m: [0.0, 6.9], height_m: [1.62, 3.0]}
  - {class: 4, name: 2-axle bus, axles: 2, spacings_m: [[5.0, 8.0]], length_m: [10.5, 14.0],
     height_m: [2.8, 3.45]}
  # A 6-tyre truck stands over 3.1 m (seeds 11-16); a car 1.5 m tall, its trailer's axle
  # unread, has a truck's wheelbase (seed 16).
  - {class: 5, name: 2-axle 6-tyre single unit, axles: 2, spacings_m: [[2.4, 8.0]],
     length_m: [4.5, 12.2], height_m: [2.2, 4.6]}

  # Cars and light trucks towing a trailer: a light lead vehicle with a single rear axle.
  - {class: 2, name: car with 1-axle trailer, groups: [1, 1, 1], lead_height_m: [0.0, 1.62],
     length_m: [5.5, 13.0]}
  - {class: 2, name: car with 2-axle trailer, groups: [1, 1, 2], lead_height_m: [0.0, 1.62],
     length_m: [5.5, 13.0]}
  - {class: 3, name: light truck with 1-axle trailer, groups: [1, 1, 1],
     lead_height_m: [1.62, 2.9], height_m: [0.0, 3.0], length_m: [6.0, 15.0]}
  - {class: 3, name: light truck with 2-axle trailer, groups: [1, 1, 2],
     lead_height_m: [1.62, 2.9], height_m: [0.0, 3.0], length_m: [6.0, 15.0]}

  # The combinations below (Classes 8-14) have a truck's cab ahead of the second axle:
  # 2.9-4.1 m tall on seeds 11-16, where cars and pickups with their trailers stood at most
  # 2.54 m there. A car towing, an axle misread, has a truck's axle groups (seed 15), not its
  # cab.

  # Three axles.
  - {class: 4, name: 3-axle coach, groups: [1, 2], length_m: [12.0, 15.0],
     height_m: [3.2, 3.9]}
  - {class: 6, name: 3-axle single unit, groups: [1, 2], length_m: [5.0, 12.2]}
  - {class: 8, name: 2-axle tractor and single-axle semitrailer, groups: [1, 1, 1],
     gaps_m: [[2.5, 7.0], [3.0, 12.0]], lead_height_m: [2.6, 4.6]}

  # Four axles: one unit (a pusher, a tri-axle or twin steer) or tractor and semitrailer.
  - {class: 7, name: 4-axle single unit, groups: [1, 3], length_m: [6.0, 12.2]}
  - {class: 7, name: 4-axle twin-steer single unit, groups: [2, 2], gaps_m: [[2.5, 6.5]],
     length_m: [6.0, 12.2]}
  - {class: 8, name: 3-axle tractor and single-axle semitrailer, groups: [1, 2, 1],
     lead_height_m: [2.6, 4.6]}
  - {class: 8, name: 2-axle tractor and tandem semitrailer, groups: [1, 1, 2],
     lead_height_m: [2.6, 4.6]}
  - {class: 7, name: single unit with 5 or more axles, axles: [5, 9], groups: [1, 4]}

  # Five axles.
  - {class: 9, name: tractor and tandem semitrailer, groups: [1, 2, 2],
     lead_height_m: [2.6, 4.6]}
  # Two tandems far apart on a long vehicle: a tractor and semitrailer whose steer axle showed
  # no wheel (no class has a tandem in front; a twin-steer unit is shorter, Class 7 above).
  - {class: 9, name: tractor and tandem semitrailer (steer axle unread), groups: [2, 2],
     gaps_m: [[5.0, 14.0]], length_m: [12.0, 25.0], lead_height_m: [2.6, 4.6]}
  - {class: 9, name: tractor and spread-tandem semitrailer, groups: [1, 2, 1, 1],
     gaps_m: [[2.5, 7.0], [5.0, 14.0], [2.45, 3.3]], lead_height_m: [2.6, 4.6]}
  - {class: 14, name: straight truck and full trailer, groups: [1, 2, 1, 1],
     lead_height_m: [2.6, 4.6]}
  - {class: 11, name: "tractor, semitrailer, dolly and pup", groups: [1, 1, 1, 1, 1],
     lead_height_m: [2.6, 4.6]}
  # Its steer axle unread: the drive axle, the semitrailer's, the dolly's and the pup's.
  - {class: 11, name: "tractor, semitrailer, dolly and pup (steer axle unread)",
     groups: [1, 1, 1, 1], gaps_m: [[5.0, 7.0], [2.5, 4.5], [5.0, 7.0]], length_m: [20.0, 25.0],
     lead_height_m: [2.6, 4.6]}
  - {class: 9, name: other 5-axle single trailer, axles: 5, length_m: [12.0, 25.0],
     lead_height_m: [2.6, 4.6]}

  # Six axles.
  - {class: 10, name: tractor and tri-axle semitrailer, groups: [1, 2, 3],
     lead_height_m: [2.6, 4.6]}
  - {class: 10, name: tri-drive tractor and tandem semitrailer, groups: [1, 3, 2],
     lead_height_m: [2.6, 4.6]}
  - {class: 12, name: 3-axle tractor pulling doubles, groups: [1, 2, 1, 1, 1],
     lead_height_m: [2.6, 4.6]}
  - {class: 10, name: other 6-axle single trailer, axles: 6, length_m: [12.0, 25.0],
     lead_height_m: [2.6, 4.6]}

  # Seven or more axles.
  - {class: 13, name: multi-trailer with 7 or more axles, axles: [7, 20],
     length_m: [20.0, 45.0], lead_height_m: [2.6, 4.6]}
  - {class: 10, name: single trailer with 7 or more axles, axles: [7, 20],
     length_m: [12.0, 25.0], lead_height_m: [2.6, 4.6]}

  # Size alone, when the axles could not be read (a far lane, a wheel hidden): only where
  # the size leaves no doubt. The rule's name tells a reader the axles did not decide.
  - {class: 1, name: motorcycle by size (axles unread), length_m: [1.5, 2.8],
     width_m: [0.0, 1.2], height_m: [0.8, 1.9]}
  - {class: 2, name: car by size (axles unread), length_m: [3.0, 5.6], width_m: [1.3, 2.1],
     height_m: [0.0, 1.62]}
  - {class: 3, name: light truck by size (axles unread), length_m: [3.5, 6.9],
     width_m: [1.5, 2.4], height_m: [1.62, 3.0]}
