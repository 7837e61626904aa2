name: course-01
track_width_m: 12
segments:
- {straight: 700}
- arc: [120, 90]
- {straight: 150}
- hairpin: [15, left]
- {straight: 120}
- arc: [40, -180]
- {straight: 250}
- s_curve: [100, 30]
- arc: [80, 90]
- {straight: 500}
- arc: [100, 90]
- {straight: 200}
