<?xml version="1.0" encoding="UTF-8"?>
<document dbat_script_version="1.0">
  <c>
    NOTE: XML comments <!-- --> is not supported. Use a c (comment)
    block instead.
  </c>
  <meta>
    <c>
      Note: The meta section section is optional and can contain anything.
      One possible use is for bookkeeping purposes.
    </c>
    
    <name>Romabundledemo</name>
    <date>2019-12-04</date>
    <author>Niclas Börlin</author>
    <version>1.1</version>
    <version_history>
      <version>
        1.0, 2019-10-02: Version presented at LC3D 2019 in Strasbourg.
      </version>
      <version>
        1.1, 2019-12-04: Added metadata section.
      </version>
    </version_history>
    
    <c>
      Note: The UUID should be unique for each script! The DBAT
      function uuid may be used to generate a new UUID.
    </c>
    <uuid>899cf814-70df-4a60-8485-f9d01155037a</uuid>
    
    <project>DBAT</project>
    <project_unit>m</project_unit>
    <purpose>
      Demonstrate self-calibration bundle adjustment without control
      points using the scripting feature of DBAT. See also
      romabundledemo_selfcal.m in the demo folder.
    </purpose>
    <datum>
      The project contains no control points. Instead, dependent
      relative orientation is used as the datum for the bundle.
    </datum>
  </meta>

  <input base_dir="$HERE">

    <c>No control points</c>
         
    <images image_base_dir="$DBAT">
      <file format="id,path">images/images.txt</file>
    </images>

    <prior_eo>
      <file format="id,x,y,z,omega,phi,kappa" units="degrees">prior/initial_eo.txt</file>
    </prior_eo>

    <image_pts>
      <file format="im,id,x,y" sxy="1">measurements/markpts.txt</file>
    </image_pts>

    <cameras>
      <file>cameras/EOS5DMarkII.xml</file>
    </cameras>
  </input>

  <operations>
    <operation min_rays="2">check_ray_count</operation>
    <operation>
      <set_initial_values>
        <io>
          <all>loaded</all>
          <aspect>1</aspect>
          <skew>0</skew>
        </io>
        <eo>
          <all>loaded</all>
        </eo>
      </set_initial_values>
    </operation>
    <operation>
      <set_bundle_estimate_params>
        <io>
          <all>true</all>
          <aspect>false</aspect>
          <skew>false</skew>
          <P>false</P>
          <K3>false</K3>
        </io>
        <eo>
          <all>true</all>
        </eo>
        <op>
          <all>true</all>
        </op>
      </set_bundle_estimate_params>
    </operation>
    <operation>forward_intersection</operation>
    <operation>
      <set_datum ref_cam="1" ref_base="longest">depend</set_datum>
    </operation>
    <operation>bundle_adjustment</operation>
  </operations>
  
  <output>
    <plots>
      <plot id="1">image</plot>
      <plot cam_size="1" ref_cam="1">iteration_trace</plot>
    </plots>
    <files base_dir="$HERE">
      <report>
        <file>result/report.txt</file>
      </report>
      <io>
        <file>result/EOS5DMarkII.xml</file>
      </io>
    </files>
  </output>
</document>
