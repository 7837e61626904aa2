# The circuit experiment's training distribution (a scenario set, README "Scenario sets"):
# the ten training courses, one drawn per episode; routes/circuits/test-course.yaml is
# held out.
name: circuits
members:
  - circuits/course-01.yaml
  - circuits/course-02.yaml
  - circuits/course-03.yaml
  - circuits/course-04.yaml
  - circuits/course-05.yaml
  - circuits/course-06.yaml
  - circuits/course-07.yaml
  - circuits/course-08.yaml
  - circuits/course-09.yaml
  - circuits/course-10.yaml
seed: 0
