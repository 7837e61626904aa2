name: course-06
track_width_m: 12
segments:
- {straight: 600}
- s_curve: [200, 25]
- {straight: 300}
- arc: [35, 90]
- {straight: 300}
- hairpin: [15, left]
- {straight: 200}
- arc: [60, -180]
- {straight: 300}
- arc: [130, 90]
- {straight: 500}
- arc: [500, 40]
- arc: [70, 50]
- {straight: 250}
