name: course-08
track_width_m: 12
segments:
- {straight: 300}
- arc: [300, 60]
- {straight: 200}
- arc: [50, 30]
- {straight: 300}
- hairpin: [14, left]
- {straight: 150}
- arc: [50, -180]
- {straight: 400}
- s_curve: [90, 50]
- arc: [60, 90]
- {straight: 900}
- arc: [120, 90]
- {straight: 300}
