<mujoco model="bh_biped rough scene">
  <!-- The biped on a height field. Level at z = 0 until bh_dyn_env.perturbations.RoughTerrain
       raises bumps on it at each reset; 4 m wide, 32 m long along the walking direction. -->
  <include file="bh_biped.xml"/>

  <option timestep="0.002"/>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.20 0.30 0.40" rgb2="0.10 0.20 0.30" width="512" height="512" mark="edge" markrgb="0.8 0.8 0.8"/>
    <material name="grid" texture="grid" texrepeat="8 64" reflectance="0.1"/>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.4 0.6 0.8" rgb2="0 0 0" width="512" height="3072"/>
    <!-- 5 cm cells; stored heights are fractions of the 0.1 m elevation. -->
    <hfield name="terrain" nrow="641" ncol="81" size="2 16 0.1 0.05"/>
  </asset>

  <worldbody>
    <light pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="hfield" hfield="terrain" pos="0 14 0" material="grid" contype="1" conaffinity="1" condim="3" friction="0.9 0.005 0.0001"/>
  </worldbody>
</mujoco>
