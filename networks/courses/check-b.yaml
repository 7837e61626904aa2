name: check-b
track_width_m: 12
segments:
- {straight: 900}
- arc: [150, 45]
- arc: [40, 45]
- {straight: 150}
- s_curve: [75, 40]
- {straight: 200}
- hairpin: [16, right]
- {straight: 150}
- arc: [60, 180]
- {straight: 400}
- arc: [90, 90]
- {straight: 200}
