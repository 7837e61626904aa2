name: course-05
track_width_m: 12
segments:
- {straight: 400}
- arc: [400, 45]
- arc: [40, 45]
- {straight: 250}
- hairpin: [16, right]
- {straight: 100}
- arc: [45, 180]
- {straight: 150}
- s_curve: [70, 45]
- arc: [110, 90]
- {straight: 700}
- arc: [60, 90]
- {straight: 250}
