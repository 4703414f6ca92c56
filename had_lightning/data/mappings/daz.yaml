# CMU "Daz-friendly" BVH conversion -> the protocol's 22 joints.
# Two joints are missing and are made explicitly:
#  - spine3: Daz goes chest -> neck. We insert a virtual joint half-way along the
#    chest->neck bone, rigidly attached to the chest (so its rotation is the chest's
#    and it adds no motion of its own); the collars hang from it as in SMPL.
#  - l_foot / r_foot (SMPL's toe joint): Daz feet end in an End Site; we take the End
#    Site as the toe joint, rigidly attached to the foot (its local rotation is identity).
name: daz
joints:
  pelvis: hip
  l_hip: lThigh
  r_hip: rThigh
  spine1: abdomen
  l_knee: lShin
  r_knee: rShin
  spine2: chest
  l_ankle: lFoot
  r_ankle: rFoot
  spine3: {between: [chest, neck], at: 0.5}
  l_foot: lFoot_end
  r_foot: rFoot_end
  neck: neck
  l_collar: lCollar
  r_collar: rCollar
  head: head
  l_shoulder: lShldr
  r_shoulder: rShldr
  l_elbow: lForeArm
  r_elbow: rForeArm
  l_wrist: lHand
  r_wrist: rHand
