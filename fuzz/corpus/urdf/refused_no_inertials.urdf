<robot name="ghost"><link name="base"/><link name="a"/>
  <joint name="j" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint></robot>
