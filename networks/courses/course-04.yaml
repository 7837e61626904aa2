name: course-04
track_width_m: 12
segments:
- {straight: 1200}
- arc: [250, 90]
- {straight: 100}
- s_curve: [30, 90]
- {straight: 200}
- arc: [70, 90]
- {straight: 1000}
- hairpin: [15, left]
- {straight: 80}
- arc: [35, -180]
- {straight: 200}
- arc: [300, 90]
- {straight: 100}
