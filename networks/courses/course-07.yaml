name: course-07
track_width_m: 12
segments:
- {straight: 800}
- arc: [90, 90]
- s_curve: [50, 70]
- {straight: 150}
- arc: [180, 90]
- {straight: 200}
- hairpin: [22, right]
- {straight: 120}
- arc: [70, 180]
- {straight: 600}
- arc: [25, 90]
- {straight: 350}
