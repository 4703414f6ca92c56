# CMU's native ASF/AMC skeleton -> the protocol's 22 joints.
# Each entry names the source joint whose position the target joint takes and whose
# rotation (corrected to aim at the target's children, see retarget.py) it inherits.
# Joints sit at bone *starts* (an ASF bone's rotation is moved to its start).
name: asf
joints:
  pelvis: root
  l_hip: lfemur
  r_hip: rfemur
  spine1: lowerback      # at the root, like every CMU skeleton: CMU's spine starts at the hips
  l_knee: ltibia
  r_knee: rtibia
  spine2: upperback
  l_ankle: lfoot
  r_ankle: rfoot
  spine3: thorax
  l_foot: ltoes
  r_foot: rtoes
  neck: lowerneck
  l_collar: lclavicle
  r_collar: rclavicle
  head: head
  l_shoulder: lhumerus
  r_shoulder: rhumerus
  l_elbow: lradius
  r_elbow: rradius
  l_wrist: lwrist
  r_wrist: rwrist
