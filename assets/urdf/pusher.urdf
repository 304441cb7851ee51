<?xml version="1.0"?>
<!-- Written by assets/urdf/pusher_urdf.py (do not edit): the arm, object and goal of
     Gymnasium's Pusher-v5 (pusher_v5.xml), masses and inertias from the geoms' densities as
     MuJoCo's inertiafromgeom computes them. Joint armature 0.04 everywhere, damping as the
     model's; only the wrist's three capsules and the object collide (frictionless, as the
     model's condim 1), with each other and with the table the env adds. -->
<robot name="pusher" xmlns:sacsim="urn:sacsim">
  <sacsim:self_collision/>
  <link name="world"/>
  <link name="r_shoulder_pan_link">
    <inertial>
      <origin xyz="0.0 0.0029910406616126804 -0.08428669882839421" rpy="0 0 0"/>
      <mass value="7.293521504574065"/>
      <inertia ixx="0.3643705395940412" ixy="0.0" ixz="0.0" iyy="0.3644760021882343" iyz="-0.006201776703613098" izz="0.036284535023763"/>
    </inertial>
    <visual>
      <origin xyz="-0.06 0.05 0.2"/>
      <geometry><sphere radius="0.05"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.06 0.05 0.2"/>
      <geometry><sphere radius="0.05"/></geometry>
    </visual>
    <visual>
      <origin xyz="-0.06 0.09 0.2"/>
      <geometry><sphere radius="0.03"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.06 0.09 0.2"/>
      <geometry><sphere radius="0.03"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
      <geometry><capsule radius="0.1" length="0.6000000000000001"/></geometry>
    </visual>
  </link>
  <joint name="r_shoulder_pan_joint" type="revolute">
    <parent link="world"/>
    <child link="r_shoulder_pan_link"/>
    <origin xyz="0.0 -0.6 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-2.2854" upper="1.714602" effort="2.0" velocity="1000"/>
    <dynamics damping="1.0"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="r_shoulder_lift_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="3.141592653589794"/>
      <inertia ixx="0.03801327110843651" ixy="0.0" ixz="0.0" iyy="0.014451326206513054" iyz="0.0" izz="0.03801327110843651"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 1.5707963267948966"/>
      <geometry><capsule radius="0.1" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="r_shoulder_lift_joint" type="revolute">
    <parent link="r_shoulder_pan_link"/>
    <child link="r_shoulder_lift_link"/>
    <origin xyz="0.1 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-0.5236" upper="1.3963" effort="2.0" velocity="1000"/>
    <dynamics damping="1.0"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="r_upper_arm_roll_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.08545132017764238"/>
      <inertia ixx="1.668814017586896e-05" ixy="0.0" ixz="0.0" iyy="0.0003760863397465414" iyz="0.0" izz="0.0003760863397465414"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.02" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="r_upper_arm_roll_joint" type="revolute">
    <parent link="r_shoulder_lift_link"/>
    <child link="r_upper_arm_roll_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5" upper="1.7" effort="2.0" velocity="1000"/>
    <dynamics damping="0.1"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="r_upper_arm_link">
    <inertial>
      <origin xyz="0.2 0.0 0.0" rpy="0 0 0"/>
      <mass value="1.6286016316209486"/>
      <inertia ixx="0.002833766839020452" ixy="0.0" ixz="0.0" iyy="0.0330081359582197" iyz="0.0" izz="0.0330081359582197"/>
    </inertial>
    <visual>
      <origin xyz="0.2 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.06" length="0.4"/></geometry>
    </visual>
  </link>
  <joint name="r_upper_arm_link_weld" type="fixed">
    <parent link="r_upper_arm_roll_link"/>
    <child link="r_upper_arm_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="r_elbow_flex_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.40715040790523715"/>
      <inertia ixx="0.0008839687744964814" ixy="0.0" ixz="0.0" iyy="0.0006351546363321701" iyz="0.0" izz="0.0008839687744964814"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 1.5707963267948966"/>
      <geometry><capsule radius="0.06" length="0.04"/></geometry>
    </visual>
  </link>
  <joint name="r_elbow_flex_joint" type="revolute">
    <parent link="r_upper_arm_link"/>
    <child link="r_elbow_flex_link"/>
    <origin xyz="0.4 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-2.3213" upper="0.0" effort="2.0" velocity="1000"/>
    <dynamics damping="0.1"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="r_forearm_roll_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.08545132017764238"/>
      <inertia ixx="1.668814017586896e-05" ixy="0.0" ixz="0.0" iyy="0.0003760863397465414" iyz="0.0" izz="0.0003760863397465414"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.02" length="0.2"/></geometry>
    </visual>
  </link>
  <joint name="r_forearm_roll_joint" type="revolute">
    <parent link="r_elbow_flex_link"/>
    <child link="r_forearm_roll_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5" upper="1.5" effort="2.0" velocity="1000"/>
    <dynamics damping="0.1"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="r_forearm_link">
    <inertial>
      <origin xyz="0.1455 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.8427322293254622"/>
      <inertia ixx="0.0010141453784869546" ixy="0.0" ixz="0.0" iyy="0.00960657230650512" iyz="0.0" izz="0.00960657230650512"/>
    </inertial>
    <visual>
      <origin xyz="0.1455 0.0 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.05" length="0.291"/></geometry>
    </visual>
  </link>
  <joint name="r_forearm_link_weld" type="fixed">
    <parent link="r_forearm_roll_link"/>
    <child link="r_forearm_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="r_wrist_flex_link">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.00502654824574367"/>
      <inertia ixx="1.338318470429252e-06" ixy="0.0" ixz="0.0" iyy="2.387610416728243e-07" iyz="0.0" izz="1.338318470429252e-06"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 1.5707963267948966"/>
      <geometry><capsule radius="0.01" length="0.04"/></geometry>
    </visual>
  </link>
  <joint name="r_wrist_flex_joint" type="revolute">
    <parent link="r_forearm_link"/>
    <child link="r_wrist_flex_link"/>
    <origin xyz="0.321 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-1.094" upper="0.0" effort="2.0" velocity="1000"/>
    <dynamics damping="0.1"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="r_wrist_roll_link">
    <inertial>
      <origin xyz="0.026388888888888896 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.1809557368467721"/>
      <inertia ixx="0.0013494271420523458" ixy="0.0" ixz="0.0" iyy="0.0002683702033670578" iyz="0.0" izz="0.001582812569629028"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 1.5707963267948966"/>
      <geometry><capsule radius="0.02" length="0.2"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 1.5707963267948966 1.5707963267948966"/>
      <geometry><capsule radius="0.02" length="0.2"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.05 -0.1 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.02" length="0.1"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.05 -0.1 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.02" length="0.1"/></geometry>
    </collision>
    <visual>
      <origin xyz="0.05 0.1 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.02" length="0.1"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.05 0.1 0.0" rpy="0.0 1.5707963267948966 0.0"/>
      <geometry><capsule radius="0.02" length="0.1"/></geometry>
    </collision>
    <sacsim:friction value="0"/>
  </link>
  <joint name="r_wrist_roll_joint" type="revolute">
    <parent link="r_wrist_flex_link"/>
    <child link="r_wrist_roll_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-1.5" upper="1.5" effort="2.0" velocity="1000"/>
    <dynamics damping="0.1"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="tips_arm">
    <inertial>
      <origin xyz="0.09999999999999999 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.002513274122871835"/>
      <inertia ixx="2.5233272193633227e-05" ixy="0.0" ixz="0.0" iyy="1.0053096491487341e-07" iyz="0.0" izz="2.5233272193633227e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.1 -0.1 0.0"/>
      <geometry><sphere radius="0.01"/></geometry>
    </visual>
    <visual>
      <origin xyz="0.1 0.1 0.0"/>
      <geometry><sphere radius="0.01"/></geometry>
    </visual>
  </link>
  <joint name="tips_arm_weld" type="fixed">
    <parent link="r_wrist_roll_link"/>
    <child link="tips_arm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
  </joint>
  <link name="object_slide_y">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="obj_slidey" type="prismatic">
    <parent link="world"/>
    <child link="object_slide_y"/>
    <origin xyz="0.45 -0.05 -0.275" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-10.3213" upper="10.3" effort="0.0" velocity="1000"/>
    <dynamics damping="0.5"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="object">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="7.853981633974485e-06"/>
      <inertia ixx="1.1453723216212794e-08" ixy="0.0" ixz="0.0" iyy="1.1453723216212794e-08" iyz="0.0" izz="9.817477042468107e-09"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </visual>
    <collision>
      <origin xyz="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.1"/></geometry>
    </collision>
    <sacsim:friction value="0"/>
  </link>
  <joint name="obj_slidex" type="prismatic">
    <parent link="object_slide_y"/>
    <child link="object"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-10.3213" upper="10.3" effort="0.0" velocity="1000"/>
    <dynamics damping="0.5"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="goal_slide_y">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="goal_slidey" type="prismatic">
    <parent link="world"/>
    <child link="goal_slide_y"/>
    <origin xyz="0.45 -0.05 -0.323" rpy="0 0 0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-10.3213" upper="10.3" effort="0.0" velocity="1000"/>
    <dynamics damping="0.5"/>
    <sacsim:armature value="0.04"/>
  </joint>
  <link name="goal">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
      <mass value="4.021238596594936e-10"/>
      <inertia ixx="6.435322167417429e-13" ixy="0.0" ixz="0.0" iyy="6.435322167417429e-13" iyz="0.0" izz="1.2867963509103798e-12"/>
    </inertial>
    <visual>
      <origin xyz="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.08" length="0.002"/></geometry>
    </visual>
  </link>
  <joint name="goal_slidex" type="prismatic">
    <parent link="goal_slide_y"/>
    <child link="goal"/>
    <origin xyz="0.0 0.0 0.0" rpy="0 0 0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-10.3213" upper="10.3" effort="0.0" velocity="1000"/>
    <dynamics damping="0.5"/>
    <sacsim:armature value="0.04"/>
  </joint>
</robot>
