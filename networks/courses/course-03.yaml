name: course-03
track_width_m: 12
segments:
- {straight: 500}
- hairpin: [20, left]
- {straight: 200}
- arc: [60, -90]
- {straight: 250}
- s_curve: [120, 40]
- arc: [200, 90]
- {straight: 300}
- arc: [45, 90]
- {straight: 350}
- arc: [90, 90]
- {straight: 200}
