# NFPA 10 (2022), Standard for Portable Fire Extinguishers, and the clear space in front of
# manual fire alarm boxes. Every quantity is in SI units (value + unit) with the standard's own
# figure beside it (original); `splatscan check --rules FILE` takes a file of this layout.
ruleset: nfpa10
title: NFPA 10 portable fire extinguishers (Class A hazards)
rules:
  - id: extinguisher-travel-distance
    check: travel_distance
    source: {standard: NFPA 10 (2022), clause: "6.2.1.1 and Table 6.2.1.1 (Class A: 75 ft maximum travel distance)"}
    applies_to: [fire extinguisher]
    severity: critical
    description: every walkable point of a storey lies within the maximum travel distance of an extinguisher, by walking distance
    params:
      max_travel: {value: 22.86, unit: m, original: 75 ft}
      min_region_area: {value: 0.5, unit: m2, original: 5.4 ft2}
  - id: extinguisher-mounting-height
    check: mounting_height
    source: {standard: NFPA 10 (2022), clause: "6.1.3.8.1 (<= 40 lb: top <= 5 ft), 6.1.3.8.2 (> 40 lb: top <= 3.5 ft), 6.1.3.8.3 (bottom >= 4 in)"}
    applies_to: [fire extinguisher]
    severity: major
    description: the top of a unit up to 18 kg at most 1.53 m above the floor (1.07 m above 18 kg), the bottom at least 0.10 m
    params:
      max_top_light: {value: 1.53, unit: m, original: 5 ft}
      max_top_heavy: {value: 1.07, unit: m, original: 3.5 ft}
      light_mass_limit: {value: 18.14, unit: kg, original: 40 lb}
      min_bottom: {value: 0.10, unit: m, original: 4 in}
      heavy_if_taller_than: {value: 0.75, unit: m, original: 29.5 in}
  - id: extinguisher-obstruction
    check: obstruction
    source: {standard: NFPA 10 (2022), clause: "6.1.3.3.1 (extinguishers not obstructed or obscured from view); NFPA 72 (2022) 17.15.6 for manual fire alarm boxes"}
    applies_to: [fire extinguisher, fire alarm]
    severity: major
    description: nothing detected within the clear depth in front of an extinguisher or a fire alarm
    params:
      clear_depth: {value: 0.91, unit: m, original: 36 in}
      clear_height: {value: 2.0, unit: m, original: 78.7 in}
      tolerance: {value: 0.05, unit: m, original: 2 in}
