name: course-09
track_width_m: 12
segments:
- {straight: 1000}
- arc: [60, 90]
- {straight: 400}
- s_curve: [25, 50]
- {straight: 200}
- arc: [450, 45]
- arc: [100, 45]
- {straight: 300}
- hairpin: [17, right]
- {straight: 100}
- arc: [40, 180]
- {straight: 500}
- arc: [200, 90]
- {straight: 300}
