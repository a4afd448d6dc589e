<?xml version="1.0" encoding="UTF-8" standalone="yes"?>
<!-- kr210ctl RSI context for KSS 8.2/8.3 (RSI 3.x), written for kr210ctl (docs/rsi.md).
     Copy with kr210ctl.rsi and kr210ctl.rsi.diagram to C:\KRC\ROBOTER\Config\User\Common\SensorInterface\.
     ETHERNET1 outputs 1..6 (AK.A1..A6) feed AXISCORR1 (the window of config/rsi.yaml axiscorr,
     relative to the start pose); output 7 (Stop) feeds STOP1, which ends RSI_MOVECORR().
     AXISCORRMON1 stops RSI when a total correction exceeds MaxA. Timeout: late replies until
     KSS29002 RSITimeout. Open and save it once in RSIVisual before use: the editor checks it. -->
<RSIObjects>
  <RSIObject ObjType="ETHERNET" ObjTypeID="64" ObjID="ETHERNET1">
    <Parameters>
      <Parameter Name="ConfigFile" ParamID="1" ParamValue="kr210ctl_ethernet.xml" IsRuntime="false" />
      <Parameter Name="Timeout" ParamID="2" ParamValue="100" />
      <Parameter Name="Flag" ParamID="4" ParamValue="1" />
      <Parameter Name="Precision" ParamID="8" ParamValue="4" />
    </Parameters>
  </RSIObject>
  <RSIObject ObjType="AXISCORR" ObjTypeID="33" ObjID="AXISCORR1">
    <Inputs>
      <Input InIdx="1" OutObjID="ETHERNET1" OutIdx="1" />
      <Input InIdx="2" OutObjID="ETHERNET1" OutIdx="2" />
      <Input InIdx="3" OutObjID="ETHERNET1" OutIdx="3" />
      <Input InIdx="4" OutObjID="ETHERNET1" OutIdx="4" />
      <Input InIdx="5" OutObjID="ETHERNET1" OutIdx="5" />
      <Input InIdx="6" OutObjID="ETHERNET1" OutIdx="6" />
    </Inputs>
    <Parameters>
      <Parameter Name="LowerLimA1" ParamID="1" ParamValue="-185.0" />
      <Parameter Name="LowerLimA2" ParamID="2" ParamValue="-50.0" />
      <Parameter Name="LowerLimA3" ParamID="3" ParamValue="-210.0" />
      <Parameter Name="LowerLimA4" ParamID="4" ParamValue="-350.0" />
      <Parameter Name="LowerLimA5" ParamID="5" ParamValue="-125.0" />
      <Parameter Name="LowerLimA6" ParamID="6" ParamValue="-350.0" />
      <Parameter Name="UpperLimA1" ParamID="13" ParamValue="185.0" />
      <Parameter Name="UpperLimA2" ParamID="14" ParamValue="85.0" />
      <Parameter Name="UpperLimA3" ParamID="15" ParamValue="65.0" />
      <Parameter Name="UpperLimA4" ParamID="16" ParamValue="350.0" />
      <Parameter Name="UpperLimA5" ParamID="17" ParamValue="125.0" />
      <Parameter Name="UpperLimA6" ParamID="18" ParamValue="350.0" />
    </Parameters>
  </RSIObject>
  <RSIObject ObjType="AXISCORRMON" ObjTypeID="82" ObjID="AXISCORRMON1">
    <Parameters>
      <Parameter Name="MaxA1" ParamID="1" ParamValue="185.0" />
      <Parameter Name="MaxA2" ParamID="2" ParamValue="85.0" />
      <Parameter Name="MaxA3" ParamID="3" ParamValue="210.0" />
      <Parameter Name="MaxA4" ParamID="4" ParamValue="350.0" />
      <Parameter Name="MaxA5" ParamID="5" ParamValue="125.0" />
      <Parameter Name="MaxA6" ParamID="6" ParamValue="350.0" />
      <Parameter Name="MaxE1" ParamID="7" ParamValue="0.0" />
      <Parameter Name="MaxE2" ParamID="8" ParamValue="0.0" />
      <Parameter Name="MaxE3" ParamID="9" ParamValue="0.0" />
      <Parameter Name="MaxE4" ParamID="10" ParamValue="0.0" />
      <Parameter Name="MaxE5" ParamID="11" ParamValue="0.0" />
      <Parameter Name="MaxE6" ParamID="12" ParamValue="0.0" />
    </Parameters>
  </RSIObject>
  <RSIObject ObjType="STOP" ObjID="STOP1">
    <Inputs>
      <Input InIdx="1" OutObjID="ETHERNET1" OutIdx="7" />
    </Inputs>
  </RSIObject>
</RSIObjects>
