# OSHA 29 CFR 1910.37(b): exit routes marked by exit signs, and signs kept visible.
ruleset: osha-exit-signs
title: OSHA 1910.37(b) exit signs
rules:
  - id: exit-sign-at-door
    check: exit_sign_at_door
    source: {standard: OSHA 29 CFR 1910.37, clause: "(b)(2) each exit marked by an 'Exit' sign; (b)(5) a door that could be mistaken for an exit marked 'Not an Exit'"}
    applies_to: [door]
    severity: major
    description: every door on an exit path has an exit sign above it or beside it (the register does not classify exits, so by default every door counts; list the others in exempt_doors)
    params:
      sign_classes: [exit sign]
      max_above: {value: 0.6, unit: m, original: 24 in}
      max_beside: {value: 0.5, unit: m, original: 20 in}
      max_off_wall: {value: 0.3, unit: m, original: 12 in}
      exempt_doors: []
  - id: exit-sign-visible
    check: exit_sign_visible
    source: {standard: OSHA 29 CFR 1910.37, clause: "(b)(2) exit signs 'clearly visible'; NFPA 101 (2021) 7.10.1.5.1 (signs readable at 100 ft)"}
    applies_to: [exit sign]
    severity: major
    description: an exit sign is not hidden behind other assets from the walking area that has a wall-free line of sight to it
    params:
      view_distance: {value: 30.48, unit: m, original: 100 ft}
      eye_height: {value: 1.6, unit: m, original: 63 in}
      max_hidden_share: {value: 0.5, unit: "1", original: 50 %}
      sample_spacing: {value: 0.5, unit: m, original: 20 in}
