<?xml version="1.0"?>
<fdm_config name="cvf" version="2.0" release="BETA"
   xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
   xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

 <fileheader>
  <author> aftc-jsb developers </author>
  <filecreationdate>2026-12-12</filecreationdate>
  <version> 1.0 </version>
  <description>
    cvf: an original twin-engine carrier-based fighter (F-14A class, wings at
    20 deg) in power-approach configuration: gear, hook and flaps/slats down,
    direct-lift-control (DLC) spoilers armed at a mid-travel bias. Built for
    the paper's three longitudinal effectors: d_e (stabilator), d_c (DLC
    spoilers), d_p (throttle of both engines), each behind a property-driven
    fault layer (paper eq. 17) and a JSBSim actuator.
  </description>
  <note>
    Sources (all public):
    - Geometry and weights: published F-14A figures (Jane's All the World's
      Aircraft; NATOPS-class public descriptions): reference wing area
      565 ft2, span 64.1 ft at 20 deg sweep, mean chord 9.8 ft, length 62.7 ft,
      empty weight 40,104 lb, maximum carrier landing weight 51,830 lb.
      Here: 49,000 lb approach weight (empty + crew/equipment + 6,000 lb fuel).
    - Inertias: not published for the F-14A; estimated by scaling the F-4C
      landing-configuration values of Heffley and Jewell, "Aircraft Handling
      Qualities Data", NASA CR-2144 (1972), by mass and by the square of the
      length/span. Estimates, stated as such.
    - Aerodynamics: coefficient build-up in the Aeromatic/DATCOM style used by
      JSBSim's stock fighters (lift-curve slope from the Helmbold formula for
      aspect ratio 7.3, induced drag from Oswald e = 0.65 with flaps down,
      tail-volume estimates for the stabilator and damping derivatives). The
      high-lift and DLC increments are sized so the aircraft is on-speed
      (alpha 7-9 deg) at 130-150 KCAS, consistent with published F-14
      power-approach speeds, and DLC changes lift by about +/-0.08 g with
      little pitching moment, as described for the F-14 DLC system.
    - Engines: Engines/TF30.xml (TF30-P-414A ratings; JSBSim's generic
      Aeromatic thrust tables).
    This is a research model for flight-control studies, not a validated
    simulation of any real aircraft.
  </note>
 </fileheader>

 <metrics>
   <wingarea  unit="FT2">  565.0 </wingarea>
   <wingspan  unit="FT" >   64.1 </wingspan>
   <wing_incidence unit="DEG"> 0.0 </wing_incidence>
   <chord     unit="FT" >    9.8 </chord>
   <htailarea unit="FT2">  140.0 </htailarea>
   <htailarm  unit="FT" >   24.0 </htailarm>
   <vtailarea unit="FT2">  170.0 </vtailarea>
   <vtailarm  unit="FT" >   22.0 </vtailarm>
   <location name="AERORP" unit="IN">
     <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z>
   </location>
   <location name="EYEPOINT" unit="IN">
     <x> -300.0 </x> <y> 0.0 </y> <z> 40.0 </z>
   </location>
   <location name="VRP" unit="IN">
     <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z>
   </location>
 </metrics>

 <mass_balance>
   <ixx unit="SLUG*FT2">  75000 </ixx>
   <iyy unit="SLUG*FT2"> 190000 </iyy>
   <izz unit="SLUG*FT2"> 255000 </izz>
   <ixz unit="SLUG*FT2">   1500 </ixz>
   <emptywt unit="LBS"> 40100 </emptywt>
   <location name="CG" unit="IN">
     <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z>
   </location>
   <pointmass name="crew-and-equipment">
     <weight unit="LBS"> 2900 </weight>
     <location unit="IN"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
   </pointmass>
 </mass_balance>

 <ground_reactions>
  <contact type="BOGEY" name="NOSE">
   <location unit="IN"> <x> -250.0 </x> <y> 0.0 </y> <z> -95.0 </z> </location>
   <static_friction> 0.8 </static_friction>
   <dynamic_friction> 0.5 </dynamic_friction>
   <rolling_friction> 0.02 </rolling_friction>
   <spring_coeff unit="LBS/FT"> 20000 </spring_coeff>
   <damping_coeff unit="LBS/FT/SEC"> 6000 </damping_coeff>
   <max_steer unit="DEG"> 70 </max_steer>
   <brake_group> NONE </brake_group>
   <retractable> 0 </retractable>
  </contact>
  <contact type="BOGEY" name="LEFT_MAIN">
   <location unit="IN"> <x> 25.0 </x> <y> -80.0 </y> <z> -95.0 </z> </location>
   <static_friction> 0.8 </static_friction>
   <dynamic_friction> 0.5 </dynamic_friction>
   <rolling_friction> 0.02 </rolling_friction>
   <spring_coeff unit="LBS/FT"> 50000 </spring_coeff>
   <damping_coeff unit="LBS/FT/SEC"> 8000 </damping_coeff>
   <max_steer unit="DEG"> 0 </max_steer>
   <brake_group> LEFT </brake_group>
   <retractable> 0 </retractable>
  </contact>
  <contact type="BOGEY" name="RIGHT_MAIN">
   <location unit="IN"> <x> 25.0 </x> <y> 80.0 </y> <z> -95.0 </z> </location>
   <static_friction> 0.8 </static_friction>
   <dynamic_friction> 0.5 </dynamic_friction>
   <rolling_friction> 0.02 </rolling_friction>
   <spring_coeff unit="LBS/FT"> 50000 </spring_coeff>
   <damping_coeff unit="LBS/FT/SEC"> 8000 </damping_coeff>
   <max_steer unit="DEG"> 0 </max_steer>
   <brake_group> RIGHT </brake_group>
   <retractable> 0 </retractable>
  </contact>
  <contact type="STRUCTURE" name="TAIL_HOOK">
   <location unit="IN"> <x> 300.0 </x> <y> 0.0 </y> <z> -60.0 </z> </location>
   <static_friction> 0.2 </static_friction>
   <dynamic_friction> 0.2 </dynamic_friction>
   <spring_coeff unit="LBS/FT"> 20000 </spring_coeff>
   <damping_coeff unit="LBS/FT/SEC"> 5000 </damping_coeff>
  </contact>
  <contact type="STRUCTURE" name="LEFT_WINGTIP">
   <location unit="IN"> <x> 60.0 </x> <y> -384.0 </y> <z> 0.0 </z> </location>
   <static_friction> 0.8 </static_friction>
   <dynamic_friction> 0.5 </dynamic_friction>
   <spring_coeff unit="LBS/FT"> 50000 </spring_coeff>
   <damping_coeff unit="LBS/FT/SEC"> 10000 </damping_coeff>
  </contact>
  <contact type="STRUCTURE" name="RIGHT_WINGTIP">
   <location unit="IN"> <x> 60.0 </x> <y> 384.0 </y> <z> 0.0 </z> </location>
   <static_friction> 0.8 </static_friction>
   <dynamic_friction> 0.5 </dynamic_friction>
   <spring_coeff unit="LBS/FT"> 50000 </spring_coeff>
   <damping_coeff unit="LBS/FT/SEC"> 10000 </damping_coeff>
  </contact>
 </ground_reactions>

 <propulsion>
   <engine file="TF30">
    <feed> 0 </feed>
    <thruster file="direct">
     <location unit="IN"> <x> 250.0 </x> <y> -25.0 </y> <z> 0.0 </z> </location>
     <orient unit="DEG"> <pitch> 0.0 </pitch> <roll> 0.0 </roll> <yaw> 0.0 </yaw> </orient>
    </thruster>
   </engine>
   <engine file="TF30">
    <feed> 0 </feed>
    <thruster file="direct">
     <location unit="IN"> <x> 250.0 </x> <y> 25.0 </y> <z> 0.0 </z> </location>
     <orient unit="DEG"> <pitch> 0.0 </pitch> <roll> 0.0 </roll> <yaw> 0.0 </yaw> </orient>
    </thruster>
   </engine>
   <tank type="FUEL" number="0">
     <location unit="IN"> <x> 0.0 </x> <y> 0.0 </y> <z> 0.0 </z> </location>
     <capacity unit="LBS"> 16200 </capacity>
     <contents unit="LBS"> 6000 </contents>
   </tank>
 </propulsion>

 <flight_control name="cvf-fcs">

  <!-- ===== Controller inputs (deviations written by aftc-jsb, physical units) ===== -->
  <property value="0"> fcs/aftc/de-cmd-deg </property>
  <property value="0"> fcs/aftc/dc-cmd-deg </property>
  <property value="0"> fcs/aftc/dp-cmd-pct </property>

  <!-- ===== Fault layer parameters (paper eq. 17), one set per actuator ===== -->
  <!-- out = ref + rho (cmd - ref) + sigma u_d ; ref = 0: physical, ref = trim: deviation form -->
  <property value="1"> fcs/elevator/fault/rho </property>
  <property value="0"> fcs/elevator/fault/sigma </property>
  <property value="0"> fcs/elevator/fault/stuck-deg </property>
  <property value="0"> fcs/elevator/fault/ref-deg </property>
  <property value="1"> fcs/dlc/fault/rho </property>
  <property value="0"> fcs/dlc/fault/sigma </property>
  <property value="0"> fcs/dlc/fault/stuck-deg </property>
  <property value="0"> fcs/dlc/fault/ref-deg </property>
  <property value="1"> fcs/throttle/fault/rho </property>
  <property value="0"> fcs/throttle/fault/sigma </property>
  <property value="0"> fcs/throttle/fault/stuck-pct </property>
  <property value="0"> fcs/throttle/fault/ref-pct </property>

  <!-- ===== Matched disturbance B (G(x) + F w) entering after the fault layer (paper eq. 18) ===== -->
  <property value="0"> fcs/elevator/disturbance-deg </property>
  <property value="0"> fcs/dlc/disturbance-deg </property>
  <property value="0"> fcs/throttle/disturbance-pct </property>

  <!-- ===== Actuator limits (properties, so faults can reduce them) ===== -->
  <property value="-33"> fcs/elevator/min-deg </property>
  <property value="13">  fcs/elevator/max-deg </property>
  <property value="40">  fcs/elevator/rate-limit-dps </property>
  <property value="0">   fcs/dlc/min-deg </property>
  <property value="20">  fcs/dlc/max-deg </property>
  <property value="60">  fcs/dlc/rate-limit-dps </property>
  <property value="8">   fcs/dlc/bias-deg </property>
  <property value="0">   fcs/throttle/min-pct </property>
  <property value="100"> fcs/throttle/max-pct </property>
  <property value="100"> fcs/throttle/rate-limit-pps </property>

  <!-- Lateral-directional hold (the paper is longitudinal): wings level, yaw damper -->
  <property value="1"> fcs/lateral-sas/engaged </property>

  <channel name="pitch: stabilator d_e">
   <fcs_function name="fcs/elevator/cmd-deg">
    <description> total stabilator command: (pilot + trim) x 25 deg + aftc deviation </description>
    <function>
     <sum>
      <product>
       <value> 25.0 </value>
       <sum>
        <property> fcs/elevator-cmd-norm </property>
        <property> fcs/pitch-trim-cmd-norm </property>
       </sum>
      </product>
      <property> fcs/aftc/de-cmd-deg </property>
     </sum>
    </function>
   </fcs_function>
   <fcs_function name="fcs/elevator/faulted-cmd-deg">
    <description> fault layer, paper eq. 17, plus the matched disturbance of eq. 18 </description>
    <function>
     <sum>
      <property> fcs/elevator/fault/ref-deg </property>
      <product>
       <property> fcs/elevator/fault/rho </property>
       <difference>
        <property> fcs/elevator/cmd-deg </property>
        <property> fcs/elevator/fault/ref-deg </property>
       </difference>
      </product>
      <product>
       <property> fcs/elevator/fault/sigma </property>
       <property> fcs/elevator/fault/stuck-deg </property>
      </product>
      <property> fcs/elevator/disturbance-deg </property>
     </sum>
    </function>
   </fcs_function>
   <actuator name="fcs/elevator-actuator">
    <input> fcs/elevator/faulted-cmd-deg </input>
    <lag> 30.0 </lag>
    <rate_limit> fcs/elevator/rate-limit-dps </rate_limit>
    <clipto>
     <min> fcs/elevator/min-deg </min>
     <max> fcs/elevator/max-deg </max>
    </clipto>
    <output> fcs/elevator-pos-deg </output>
   </actuator>
  </channel>

  <channel name="lift: DLC spoilers d_c">
   <fcs_function name="fcs/dlc/cmd-deg">
    <description> total DLC spoiler command: bias + aftc deviation </description>
    <function>
     <sum>
      <property> fcs/dlc/bias-deg </property>
      <property> fcs/aftc/dc-cmd-deg </property>
     </sum>
    </function>
   </fcs_function>
   <fcs_function name="fcs/dlc/faulted-cmd-deg">
    <description> fault layer, paper eq. 17, plus the matched disturbance of eq. 18 </description>
    <function>
     <sum>
      <property> fcs/dlc/fault/ref-deg </property>
      <product>
       <property> fcs/dlc/fault/rho </property>
       <difference>
        <property> fcs/dlc/cmd-deg </property>
        <property> fcs/dlc/fault/ref-deg </property>
       </difference>
      </product>
      <product>
       <property> fcs/dlc/fault/sigma </property>
       <property> fcs/dlc/fault/stuck-deg </property>
      </product>
      <property> fcs/dlc/disturbance-deg </property>
     </sum>
    </function>
   </fcs_function>
   <actuator name="fcs/dlc-actuator">
    <input> fcs/dlc/faulted-cmd-deg </input>
    <lag> 40.0 </lag>
    <rate_limit> fcs/dlc/rate-limit-dps </rate_limit>
    <clipto>
     <min> fcs/dlc/min-deg </min>
     <max> fcs/dlc/max-deg </max>
    </clipto>
    <output> fcs/dlc/pos-deg </output>
   </actuator>
  </channel>

  <channel name="thrust: throttle d_p (both engines)">
   <fcs_function name="fcs/throttle/cmd-pct">
    <description> total throttle command: 100 x throttle-cmd-norm[0] + aftc deviation </description>
    <function>
     <sum>
      <product>
       <value> 100.0 </value>
       <property> fcs/throttle-cmd-norm[0] </property>
      </product>
      <property> fcs/aftc/dp-cmd-pct </property>
     </sum>
    </function>
   </fcs_function>
   <fcs_function name="fcs/throttle/faulted-cmd-pct">
    <description> fault layer, paper eq. 17, plus the matched disturbance of eq. 18 </description>
    <function>
     <sum>
      <property> fcs/throttle/fault/ref-pct </property>
      <product>
       <property> fcs/throttle/fault/rho </property>
       <difference>
        <property> fcs/throttle/cmd-pct </property>
        <property> fcs/throttle/fault/ref-pct </property>
       </difference>
      </product>
      <product>
       <property> fcs/throttle/fault/sigma </property>
       <property> fcs/throttle/fault/stuck-pct </property>
      </product>
      <property> fcs/throttle/disturbance-pct </property>
     </sum>
    </function>
   </fcs_function>
   <actuator name="fcs/throttle-actuator">
    <input> fcs/throttle/faulted-cmd-pct </input>
    <rate_limit> fcs/throttle/rate-limit-pps </rate_limit>
    <clipto>
     <min> fcs/throttle/min-pct </min>
     <max> fcs/throttle/max-pct </max>
    </clipto>
    <output> fcs/throttle/pos-pct </output>
   </actuator>
   <pure_gain name="fcs/throttle/pos-norm">
    <input> fcs/throttle/pos-pct </input>
    <gain> 0.01 </gain>
    <output> fcs/throttle-pos-norm[0] </output>
    <output> fcs/throttle-pos-norm[1] </output>
   </pure_gain>
  </channel>

  <channel name="lateral-directional hold">
   <fcs_function name="fcs/aileron/cmd-norm">
    <function>
     <sum>
      <property> fcs/aileron-cmd-norm </property>
      <property> fcs/roll-trim-cmd-norm </property>
      <product>
       <property> fcs/lateral-sas/engaged </property>
       <sum>
        <product> <value> -1.0 </value> <property> attitude/phi-rad </property> </product>
        <product> <value> -0.5 </value> <property> velocities/p-aero-rad_sec </property> </product>
       </sum>
      </product>
     </sum>
    </function>
    <clipto> <min> -1 </min> <max> 1 </max> </clipto>
   </fcs_function>
   <actuator name="fcs/aileron-actuator">
    <input> fcs/aileron/cmd-norm </input>
    <lag> 30.0 </lag>
    <rate_limit> 2.0 </rate_limit>
    <output> fcs/left-aileron-pos-norm </output>
   </actuator>
   <pure_gain name="fcs/aileron/pos-rad">
    <input> fcs/left-aileron-pos-norm </input>
    <gain> 0.35 </gain>
    <output> fcs/left-aileron-pos-rad </output>
   </pure_gain>
   <fcs_function name="fcs/rudder/cmd-norm">
    <function>
     <sum>
      <property> fcs/rudder-cmd-norm </property>
      <property> fcs/yaw-trim-cmd-norm </property>
      <product>
       <property> fcs/lateral-sas/engaged </property>
       <product> <value> 1.5 </value> <property> velocities/r-aero-rad_sec </property> </product>
      </product>
     </sum>
    </function>
    <clipto> <min> -1 </min> <max> 1 </max> </clipto>
   </fcs_function>
   <actuator name="fcs/rudder-actuator">
    <input> fcs/rudder/cmd-norm </input>
    <lag> 30.0 </lag>
    <rate_limit> 2.0 </rate_limit>
    <output> fcs/rudder-pos-norm </output>
   </actuator>
   <pure_gain name="fcs/rudder/pos-rad">
    <input> fcs/rudder-pos-norm </input>
    <gain> 0.52 </gain>
    <output> fcs/rudder-pos-rad </output>
   </pure_gain>
  </channel>

 </flight_control>

 <aerodynamics>

  <function name="aero/function/landing-config">
   <description> 1 with flaps and slats fully down (power approach) </description>
   <property> fcs/flap-pos-norm </property>
  </function>

  <axis name="LIFT">
   <function name="aero/coefficient/CLalpha">
    <description> Lift due to alpha, flaps-up basic wing (stall near 20 deg with slats) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <table>
      <independentVar lookup="row"> aero/alpha-rad </independentVar>
      <tableData>
       -0.20  -0.66
        0.00   0.10
        0.21   0.90
        0.28   1.12
        0.35   1.22
        0.42   1.14
        0.60   0.80
        1.00   0.40
        1.57   0.00
      </tableData>
     </table>
    </product>
   </function>
   <function name="aero/coefficient/dCLflap">
    <description> Lift increment, flaps and slats down </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> fcs/flap-pos-norm </property>
     <value> 0.77 </value>
    </product>
   </function>
   <function name="aero/coefficient/CLde">
    <description> Lift due to stabilator </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> fcs/elevator-pos-rad </property>
     <value> 0.45 </value>
    </product>
   </function>
   <function name="aero/coefficient/CLdc">
    <description> Lift due to DLC spoilers (per deg, negative: spoilers dump lift) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> fcs/dlc/pos-deg </property>
     <value> -0.0105 </value>
    </product>
   </function>
   <function name="aero/coefficient/CLq">
    <description> Lift due to pitch rate </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> aero/ci2vel </property>
     <property> velocities/q-aero-rad_sec </property>
     <value> 4.0 </value>
    </product>
   </function>
   <function name="aero/coefficient/CLadot">
    <description> Lift due to alpha rate </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> aero/ci2vel </property>
     <property> aero/alphadot-rad_sec </property>
     <value> 1.5 </value>
    </product>
   </function>
  </axis>

  <axis name="DRAG">
   <function name="aero/coefficient/CD0">
    <description> Drag at zero lift, clean </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <table>
      <independentVar lookup="row"> aero/alpha-rad </independentVar>
      <tableData>
       -1.57  1.50
       -0.26  0.032
        0.00  0.021
        0.26  0.032
        1.57  1.50
      </tableData>
     </table>
    </product>
   </function>
   <function name="aero/coefficient/CDi">
    <description> Induced drag, K = 1/(pi e AR), e = 0.65, AR = 7.27 </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> aero/cl-squared </property>
     <value> 0.067 </value>
    </product>
   </function>
   <function name="aero/coefficient/CDflap">
    <description> Drag due to flaps and slats </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> fcs/flap-pos-norm </property>
     <value> 0.080 </value>
    </product>
   </function>
   <function name="aero/coefficient/CDgear">
    <description> Drag due to gear and hook (fixed down) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <value> 0.036 </value>
    </product>
   </function>
   <function name="aero/coefficient/CDdc">
    <description> Drag due to DLC spoilers (per deg) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> fcs/dlc/pos-deg </property>
     <value> 0.0022 </value>
    </product>
   </function>
   <function name="aero/coefficient/CDde">
    <description> Drag due to stabilator deflection </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> fcs/mag-elevator-pos-rad </property>
     <value> 0.04 </value>
    </product>
   </function>
   <function name="aero/coefficient/CDbeta">
    <description> Drag due to sideslip </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <abs><property> aero/beta-rad </property></abs>
     <value> 0.2 </value>
    </product>
   </function>
  </axis>

  <axis name="SIDE">
   <function name="aero/coefficient/CYb">
    <description> Side force due to beta </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> aero/beta-rad </property>
     <value> -0.9 </value>
    </product>
   </function>
   <function name="aero/coefficient/CYdr">
    <description> Side force due to rudder </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> fcs/rudder-pos-rad </property>
     <value> 0.15 </value>
    </product>
   </function>
  </axis>

  <axis name="ROLL">
   <function name="aero/coefficient/Clb">
    <description> Roll moment due to beta (dihedral effect) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> aero/beta-rad </property>
     <value> -0.08 </value>
    </product>
   </function>
   <function name="aero/coefficient/Clp">
    <description> Roll damping </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> aero/bi2vel </property>
     <property> velocities/p-aero-rad_sec </property>
     <value> -0.40 </value>
    </product>
   </function>
   <function name="aero/coefficient/Clr">
    <description> Roll moment due to yaw rate </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> aero/bi2vel </property>
     <property> velocities/r-aero-rad_sec </property>
     <value> 0.25 </value>
    </product>
   </function>
   <function name="aero/coefficient/Clda">
    <description> Roll moment due to roll control (spoilers + differential stabilator) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> fcs/left-aileron-pos-rad </property>
     <value> 0.06 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cldr">
    <description> Roll moment due to rudder </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> fcs/rudder-pos-rad </property>
     <value> 0.01 </value>
    </product>
   </function>
  </axis>

  <axis name="PITCH">
   <function name="aero/coefficient/Cm0">
    <description> Pitch moment at zero alpha, clean </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/cbarw-ft </property>
     <value> 0.06 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cmalpha">
    <description> Pitch moment due to alpha (static margin about 24 % MAC) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/cbarw-ft </property>
     <property> aero/alpha-rad </property>
     <value> -0.90 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cmflap">
    <description> Pitch moment due to flaps and slats (nose down) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/cbarw-ft </property>
     <property> fcs/flap-pos-norm </property>
     <value> -0.05 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cmde">
    <description> Pitch moment due to stabilator </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/cbarw-ft </property>
     <property> fcs/elevator-pos-rad </property>
     <value> -1.20 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cmdc">
    <description> Pitch moment due to DLC spoilers (per deg; small by design) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/cbarw-ft </property>
     <property> fcs/dlc/pos-deg </property>
     <value> 0.0006 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cmq">
    <description> Pitch damping </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/cbarw-ft </property>
     <property> aero/ci2vel </property>
     <property> velocities/q-aero-rad_sec </property>
     <value> -15.0 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cmadot">
    <description> Pitch moment due to alpha rate </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/cbarw-ft </property>
     <property> aero/ci2vel </property>
     <property> aero/alphadot-rad_sec </property>
     <value> -6.0 </value>
    </product>
   </function>
  </axis>

  <axis name="YAW">
   <function name="aero/coefficient/Cnb">
    <description> Yaw moment due to beta (weathercock) </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> aero/beta-rad </property>
     <value> 0.10 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cnr">
    <description> Yaw damping </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> aero/bi2vel </property>
     <property> velocities/r-aero-rad_sec </property>
     <value> -0.25 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cndr">
    <description> Yaw moment due to rudder </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> fcs/rudder-pos-rad </property>
     <value> -0.07 </value>
    </product>
   </function>
   <function name="aero/coefficient/Cnda">
    <description> Yaw moment due to roll control </description>
    <product>
     <property> aero/qbar-psf </property>
     <property> metrics/Sw-sqft </property>
     <property> metrics/bw-ft </property>
     <property> fcs/left-aileron-pos-rad </property>
     <value> 0.005 </value>
    </product>
   </function>
  </axis>
 </aerodynamics>
</fdm_config>
