<!-- kr210ctl's RSI ethernet configuration for the KR C4 (C:\KRC\ROBOTER\Config\User\Common\SensorInterface\).
     Written for kr210ctl (docs/rsi.md, "First day with a KR C4"). It must match config/rsi.yaml:
       IP_NUMBER = the PC's address on the RSI subnet (rsi.yaml listen.address)
       PORT      = rsi.yaml listen.port
       SENTYPE   = rsi.yaml sentype (the Type of every <Sen> reply)
     SEND: what the KRC sends in <Rob> every cycle; the backend reads AIPos, ASPos, Delay and IPOC
     (RIst and RSol are parsed and checked, not used). RECEIVE: what the PC answers in <Sen>;
     AK.A1..A6 hold their last value (HOLDON 1) when a reply is missing; Stop ends RSI_MOVECORR().
     A test (tests/rsi_backend/shipped_files_test.cpp) checks these lists against the backend. -->
<ROOT>
  <CONFIG>
    <IP_NUMBER>192.168.10.2</IP_NUMBER>
    <PORT>49152</PORT>
    <SENTYPE>KR210CTL</SENTYPE>
    <ONLYSEND>FALSE</ONLYSEND>
  </CONFIG>
  <SEND>
    <ELEMENTS>
      <ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL" />
      <ELEMENT TAG="DEF_RSol" TYPE="DOUBLE" INDX="INTERNAL" />
      <ELEMENT TAG="DEF_AIPos" TYPE="DOUBLE" INDX="INTERNAL" />
      <ELEMENT TAG="DEF_ASPos" TYPE="DOUBLE" INDX="INTERNAL" />
      <ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL" />
    </ELEMENTS>
  </SEND>
  <RECEIVE>
    <ELEMENTS>
      <ELEMENT TAG="AK.A1" TYPE="DOUBLE" INDX="1" HOLDON="1" />
      <ELEMENT TAG="AK.A2" TYPE="DOUBLE" INDX="2" HOLDON="1" />
      <ELEMENT TAG="AK.A3" TYPE="DOUBLE" INDX="3" HOLDON="1" />
      <ELEMENT TAG="AK.A4" TYPE="DOUBLE" INDX="4" HOLDON="1" />
      <ELEMENT TAG="AK.A5" TYPE="DOUBLE" INDX="5" HOLDON="1" />
      <ELEMENT TAG="AK.A6" TYPE="DOUBLE" INDX="6" HOLDON="1" />
      <ELEMENT TAG="Stop" TYPE="BOOL" INDX="7" HOLDON="0" />
    </ELEMENTS>
  </RECEIVE>
</ROOT>
