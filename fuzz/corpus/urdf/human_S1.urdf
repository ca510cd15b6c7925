<?xml version="1.0"?>
<!-- written by dynid 0.1.0 -->
<robot name="human">
  <link name="world"/>
  <link name="pelvis">
    <inertial>
      <origin xyz="0.009335576878806177 0.008643553492115152 0.046783386072081344" rpy="0 0 0"/>
      <mass value="7.788012325096836"/>
      <inertia ixx="0.05794077903588998" ixy="-0.0026920151936950035" ixz="0.0018486326103556883" iyy="0.05673499610738923" iyz="0.0011303809971161135" izz="0.051271056308590475"/>
    </inertial>
  </link>
  <link name="lumbar_link1"/>
  <link name="lumbar_link2"/>
  <link name="torso">
    <inertial>
      <origin xyz="-0.00030121716002983265 0.006316702052484465 0.22845446205557182" rpy="0 0 0"/>
      <mass value="21.28549855200231"/>
      <inertia ixx="0.5226426565232412" ixy="-0.010821123560007051" ixz="0.004392073553264874" iyy="0.37136237154371177" iyz="-0.0035868186326867522" izz="0.21588199097222516"/>
    </inertial>
  </link>
  <link name="neck_link1"/>
  <link name="neck_link2"/>
  <link name="head">
    <inertial>
      <origin xyz="0.004295535858371581 -0.003103287215328431 0.12422043131127228" rpy="0 0 0"/>
      <mass value="5.002360687062461"/>
      <inertia ixx="0.023534828997612903" ixy="-0.0005864435441477203" ixz="0.00011414954476017146" iyy="0.023880753918148145" iyz="-0.0001676978884194635" izz="0.016666196748313884"/>
    </inertial>
  </link>
  <link name="l_shoulder_link1"/>
  <link name="l_shoulder_link2"/>
  <link name="l_upper_arm">
    <inertial>
      <origin xyz="0.0015593098609501031 -0.0010515611656794401 -0.15717552733103615" rpy="0 0 0"/>
      <mass value="1.9370824099189217"/>
      <inertia ixx="0.011772624445281266" ixy="-9.227198410765282e-5" ixz="0.0001237735120098277" iyy="0.010239288675479866" iyz="0.0003713208086299689" izz="0.00461516321538188"/>
    </inertial>
  </link>
  <link name="l_elbow_link"/>
  <link name="l_forearm">
    <inertial>
      <origin xyz="-0.0016320752094438416 0.003914424089738197 -0.1149505615227037" rpy="0 0 0"/>
      <mass value="1.2515156793761462"/>
      <inertia ixx="0.00502252548750599" ixy="4.6036764432181405e-6" ixz="-8.929387475348162e-6" iyy="0.004572286942095993" iyz="0.00015960738729834734" izz="0.0013010123121397048"/>
    </inertial>
  </link>
  <link name="l_hand">
    <inertial>
      <origin xyz="-0.0002009042194314724 0.003153665775970447 -0.06839235203270319" rpy="0 0 0"/>
      <mass value="0.4173070824057461"/>
      <inertia ixx="0.0015235779896452233" ixy="1.3188872811148556e-5" ixz="6.664809049918862e-7" iyy="0.0009955230831856837" iyz="-4.755894680723713e-5" izz="0.0006142423102176253"/>
    </inertial>
  </link>
  <link name="r_shoulder_link1"/>
  <link name="r_shoulder_link2"/>
  <link name="r_upper_arm">
    <inertial>
      <origin xyz="0.0025768903252179117 0.004425073720505223 -0.1602681073329626" rpy="0 0 0"/>
      <mass value="1.855610989035724"/>
      <inertia ixx="0.01343834899956961" ixy="-9.265555930422621e-5" ixz="0.0002774005580659457" iyy="0.0122972820497904" iyz="7.372294436490444e-5" izz="0.0036337110360182283"/>
    </inertial>
  </link>
  <link name="r_elbow_link"/>
  <link name="r_forearm">
    <inertial>
      <origin xyz="-0.00012542577013485392 -0.001760159575094218 -0.12613675612623093" rpy="0 0 0"/>
      <mass value="1.1775339698030047"/>
      <inertia ixx="0.005226096607318379" ixy="2.7298901010942635e-7" ixz="-6.219622346674688e-5" iyy="0.004776058402742471" iyz="-5.112112860986332e-6" izz="0.0013122495085505924"/>
    </inertial>
  </link>
  <link name="r_hand">
    <inertial>
      <origin xyz="-0.0016589633160568184 0.003704094129583937 -0.05749853084936457" rpy="0 0 0"/>
      <mass value="0.39400248540114985"/>
      <inertia ixx="0.001335411548426245" ixy="-8.128064843722115e-6" ixz="5.18337490089436e-6" iyy="0.0009053041205875124" iyz="-1.4312096616306015e-5" izz="0.0005088810021442097"/>
    </inertial>
  </link>
  <link name="l_hip_link1"/>
  <link name="l_hip_link2"/>
  <link name="l_thigh">
    <inertial>
      <origin xyz="-0.004926515958762171 0.0007932537121555949 -0.1630366673522393" rpy="0 0 0"/>
      <mass value="9.786495860954432"/>
      <inertia ixx="0.21176014026175688" ixy="-0.0014736091178571562" ixz="1.7571665043066703e-6" iyy="0.20629594185407152" iyz="-0.0011763157524230447" izz="0.03776903440876648"/>
    </inertial>
  </link>
  <link name="l_shank">
    <inertial>
      <origin xyz="0.00347615180298517 -0.0007475666431856654 -0.1857220859802446" rpy="0 0 0"/>
      <mass value="2.8520079663979168"/>
      <inertia ixx="0.036050420478521694" ixy="-0.00010170390326131785" ixz="0.0004211219691965236" iyy="0.03570813769771852" iyz="-0.00011500139797240058" izz="0.005174391967705936"/>
    </inertial>
  </link>
  <link name="l_ankle_link"/>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.0648139707079617 0.0006202076966606761 -0.01650796484002025" rpy="0 0 0"/>
      <mass value="0.9072115103473367"/>
      <inertia ixx="0.000863235607854154" ixy="0.00010019071848512929" ixz="3.1865775952673054e-5" iyy="0.003821750650970147" iyz="-2.0817653190185477e-5" izz="0.004139335390156642"/>
    </inertial>
  </link>
  <link name="r_hip_link1"/>
  <link name="r_hip_link2"/>
  <link name="r_thigh">
    <inertial>
      <origin xyz="-0.005447613670737239 0.00012678362466848173 -0.15532143967125353" rpy="0 0 0"/>
      <mass value="9.092246487926475"/>
      <inertia ixx="0.16739253273708943" ixy="0.0002393156016143089" ixz="0.00378948898590191" iyy="0.16442296155307312" iyz="-4.7400776909596566e-5" izz="0.03665502999105767"/>
    </inertial>
  </link>
  <link name="r_shank">
    <inertial>
      <origin xyz="0.002658794003188599 0.007377590079412621 -0.1839064943453304" rpy="0 0 0"/>
      <mass value="3.3180532463551007"/>
      <inertia ixx="0.037347969415078994" ixy="-0.00024217579738709927" ixz="-0.00023507936422922774" iyy="0.03489701330762904" iyz="-0.0003677229010953546" izz="0.006499454313144489"/>
    </inertial>
  </link>
  <link name="r_ankle_link"/>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.05945553422635081 3.6330517623114265e-5 -0.019990802089481095" rpy="0 0 0"/>
      <mass value="0.9350607479164396"/>
      <inertia ixx="0.0009635642606155167" ixy="9.003869324994598e-5" ixz="3.313428495291151e-5" iyy="0.002843925245323898" iyz="1.3718111005889308e-5" izz="0.0032803182030320213"/>
    </inertial>
  </link>
  <joint name="base" type="floating">
    <parent link="world"/>
    <child link="pelvis"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
  </joint>
  <joint name="lumbar_x" type="continuous">
    <parent link="pelvis"/>
    <child link="lumbar_link1"/>
    <origin xyz="0.0 0.0 0.1439425617461229" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="lumbar_y" type="continuous">
    <parent link="lumbar_link1"/>
    <child link="lumbar_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="lumbar_z" type="continuous">
    <parent link="lumbar_link2"/>
    <child link="torso"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="neck_x" type="continuous">
    <parent link="torso"/>
    <child link="neck_link1"/>
    <origin xyz="0.0 0.0 0.4520804135554279" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="neck_y" type="continuous">
    <parent link="neck_link1"/>
    <child link="neck_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="neck_z" type="continuous">
    <parent link="neck_link2"/>
    <child link="head"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="l_shoulder_x" type="continuous">
    <parent link="torso"/>
    <child link="l_shoulder_link1"/>
    <origin xyz="0.0 0.17200000000000001 0.36533946008041346" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="l_shoulder_y" type="continuous">
    <parent link="l_shoulder_link1"/>
    <child link="l_shoulder_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="l_shoulder_z" type="continuous">
    <parent link="l_shoulder_link2"/>
    <child link="l_upper_arm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="l_elbow" type="continuous">
    <parent link="l_upper_arm"/>
    <child link="l_elbow_link"/>
    <origin xyz="0.0 0.0 -0.27830212521539344" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="l_pronation" type="continuous">
    <parent link="l_elbow_link"/>
    <child link="l_forearm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="l_wrist" type="continuous">
    <parent link="l_forearm"/>
    <child link="l_hand"/>
    <origin xyz="0.0 0.0 -0.265656519241815" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="r_shoulder_x" type="continuous">
    <parent link="torso"/>
    <child link="r_shoulder_link1"/>
    <origin xyz="0.0 -0.17200000000000001 0.36533946008041346" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="r_shoulder_y" type="continuous">
    <parent link="r_shoulder_link1"/>
    <child link="r_shoulder_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="r_shoulder_z" type="continuous">
    <parent link="r_shoulder_link2"/>
    <child link="r_upper_arm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="r_elbow" type="continuous">
    <parent link="r_upper_arm"/>
    <child link="r_elbow_link"/>
    <origin xyz="0.0 0.0 -0.27830212521539344" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="r_pronation" type="continuous">
    <parent link="r_elbow_link"/>
    <child link="r_forearm"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="r_wrist" type="continuous">
    <parent link="r_forearm"/>
    <child link="r_hand"/>
    <origin xyz="0.0 0.0 -0.265656519241815" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="l_hip_x" type="continuous">
    <parent link="pelvis"/>
    <child link="l_hip_link1"/>
    <origin xyz="0.0 0.07978888888888888 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="l_hip_y" type="continuous">
    <parent link="l_hip_link1"/>
    <child link="l_hip_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="l_hip_z" type="continuous">
    <parent link="l_hip_link2"/>
    <child link="l_thigh"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="l_knee" type="continuous">
    <parent link="l_thigh"/>
    <child link="l_shank"/>
    <origin xyz="0.0 0.0 -0.4171074095347501" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="l_ankle_y" type="continuous">
    <parent link="l_shank"/>
    <child link="l_ankle_link"/>
    <origin xyz="0.0 0.0 -0.4287650775416427" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="l_ankle_x" type="continuous">
    <parent link="l_ankle_link"/>
    <child link="l_foot"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="r_hip_x" type="continuous">
    <parent link="pelvis"/>
    <child link="r_hip_link1"/>
    <origin xyz="0.0 -0.07978888888888888 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <joint name="r_hip_y" type="continuous">
    <parent link="r_hip_link1"/>
    <child link="r_hip_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="r_hip_z" type="continuous">
    <parent link="r_hip_link2"/>
    <child link="r_thigh"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
  </joint>
  <joint name="r_knee" type="continuous">
    <parent link="r_thigh"/>
    <child link="r_shank"/>
    <origin xyz="0.0 0.0 -0.4171074095347501" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="r_ankle_y" type="continuous">
    <parent link="r_shank"/>
    <child link="r_ankle_link"/>
    <origin xyz="0.0 0.0 -0.4287650775416427" rpy="0.0 -0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
  </joint>
  <joint name="r_ankle_x" type="continuous">
    <parent link="r_ankle_link"/>
    <child link="r_foot"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
  </joint>
  <link name="waist"/>
  <joint name="waist_site" type="fixed">
    <parent link="pelvis"/>
    <child link="waist"/>
    <origin xyz="-0.09879379666858128 0.0 0.1439425617461229" rpy="0.0 -0.0 0.0"/>
  </joint>
  <link name="head_top"/>
  <joint name="head_top_site" type="fixed">
    <parent link="head"/>
    <child link="head_top"/>
    <origin xyz="0.0 0.0 0.2399701321079839" rpy="0.0 -0.0 0.0"/>
  </joint>
  <link name="l_wrist_site"/>
  <joint name="l_wrist_site_site" type="fixed">
    <parent link="l_forearm"/>
    <child link="l_wrist_site"/>
    <origin xyz="0.0 0.0 -0.265656519241815" rpy="0.0 -0.0 0.0"/>
  </joint>
  <link name="l_palm"/>
  <joint name="l_palm_site" type="fixed">
    <parent link="l_hand"/>
    <child link="l_palm"/>
    <origin xyz="0.0 0.0 -0.042580126364158526" rpy="0.0 -0.0 0.0"/>
  </joint>
  <link name="r_wrist_site"/>
  <joint name="r_wrist_site_site" type="fixed">
    <parent link="r_forearm"/>
    <child link="r_wrist_site"/>
    <origin xyz="0.0 0.0 -0.265656519241815" rpy="0.0 -0.0 0.0"/>
  </joint>
  <link name="r_palm"/>
  <joint name="r_palm_site" type="fixed">
    <parent link="r_hand"/>
    <child link="r_palm"/>
    <origin xyz="0.0 0.0 -0.042580126364158526" rpy="0.0 -0.0 0.0"/>
  </joint>
  <link name="l_sole"/>
  <joint name="l_sole_site" type="fixed">
    <parent link="l_foot"/>
    <child link="l_sole"/>
    <origin xyz="0.0 0.0 -0.038134405514072434" rpy="0.0 -0.0 0.0"/>
  </joint>
  <link name="r_sole"/>
  <joint name="r_sole_site" type="fixed">
    <parent link="r_foot"/>
    <child link="r_sole"/>
    <origin xyz="0.0 0.0 -0.038134405514072434" rpy="0.0 -0.0 0.0"/>
  </joint>
</robot>
