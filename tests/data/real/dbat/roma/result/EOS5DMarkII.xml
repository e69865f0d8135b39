<?xml version="1.0" encoding="utf-8"?>
<document dbat_camera_version="1.0">
   <cameras>
      <camera>
         <id>1</id>
         <name>Canon EOS 5D Mark II</name>
         <unit>mm</unit>
         <calibrated>yes</calibrated>
         <sensor>36,24</sensor>
         <image>5616,3744</image>
         <aspect>1</aspect>
         <focal>7.5</focal>
         <model>3</model>
         <nK>3</nK>
         <nP>2</nP>
         <cc>24.5425002994450807</cc>
         <pp>18.0816295411089882,12.0164475994770967</pp>
         <skew>0</skew>
         <K>0.000221523347553201198,-1.86984852928280264e-07,0</K>
         <P>0,0</P>
      </camera>
   </cameras>
</document>