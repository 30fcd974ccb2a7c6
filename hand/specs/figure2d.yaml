# A planar 2-D human figure seen from the front: torso, head, two 2-link arms, two 2-link legs.
# Units are pixels at pose scale 1; the model origin (pose [tx, ty]) is mid-height of the figure.
# Frames: u along each link, v to the image left (at rest), w towards the camera; in-plane
# joints turn about w ([0, 0, 1]), positive from u towards v. The figure faces the camera, so
# its left side is on the image right (-v). Positive left_shoulder / left_hip raise the left
# limb sideways, negative right_shoulder / right_hip the right one; elbows bend towards the body.
name: figure2d
description: Planar human figure (torso, head, 2-link arms and legs), 9 in-plane joints.
links:
  - name: torso
    length: 64
    width_base: 30
    width_tip: 38
    offset: [-12, 0]
  - name: head
    parent: torso
    length: 26
    width_base: 14
    width_tip: 22
    offset: [66, 0]
    joints:
      - {name: neck, axis: [0, 0, 1], limits: [-40, 40]}
  - name: left_upper_arm
    parent: torso
    length: 36
    width_base: 11
    width_tip: 9
    offset: [60, -20]
    rest_angle: -165
    joints:
      - {name: left_shoulder, axis: [0, 0, 1], limits: [-30, 170]}
  - name: left_forearm
    parent: left_upper_arm
    length: 34
    width_base: 9
    width_tip: 7
    joints:
      - {name: left_elbow, axis: [0, 0, 1], limits: [0, 150]}
  - name: right_upper_arm
    parent: torso
    length: 36
    width_base: 11
    width_tip: 9
    offset: [60, 20]
    rest_angle: 165
    joints:
      - {name: right_shoulder, axis: [0, 0, 1], limits: [-170, 30]}
  - name: right_forearm
    parent: right_upper_arm
    length: 34
    width_base: 9
    width_tip: 7
    joints:
      - {name: right_elbow, axis: [0, 0, 1], limits: [-150, 0]}
  - name: left_thigh
    parent: torso
    length: 46
    width_base: 15
    width_tip: 11
    offset: [2, -8]
    rest_angle: -176
    joints:
      - {name: left_hip, axis: [0, 0, 1], limits: [-30, 90]}
  - name: left_shin
    parent: left_thigh
    length: 44
    width_base: 11
    width_tip: 8
    joints:
      - {name: left_knee, axis: [0, 0, 1], limits: [-140, 0]}
  - name: right_thigh
    parent: torso
    length: 46
    width_base: 15
    width_tip: 11
    offset: [2, 8]
    rest_angle: 176
    joints:
      - {name: right_hip, axis: [0, 0, 1], limits: [-90, 30]}
  - name: right_shin
    parent: right_thigh
    length: 44
    width_base: 11
    width_tip: 8
    joints:
      - {name: right_knee, axis: [0, 0, 1], limits: [0, 140]}
end_effectors: [head, left_forearm, right_forearm, left_shin, right_shin]
