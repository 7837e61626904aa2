name: course-10
track_width_m: 12
segments:
- {straight: 600}
- arc: [150, 90]
- {straight: 300}
- hairpin: [15, left]
- {straight: 150}
- arc: [45, -180]
- hairpin: [15, left]
- {straight: 150}
- arc: [45, -180]
- {straight: 200}
- arc: [40, 90]
- s_curve: [150, 30]
- {straight: 400}
- arc: [250, 90]
- {straight: 300}
