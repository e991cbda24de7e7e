<routes xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
    <vType id="Car" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vType id="Truck" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <route id="route_dir1" edges="dir1"/>
    <route id="route_dir2" edges="dir2"/>
    <vType id="Truck_1" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.30" width="2.48" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="1" type="Truck_1" route="route_dir2" depart="0.00" departLane="0" departPos="484.93" departSpeed="21.08"/>
    <vType id="Car_2" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.84" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="2" type="Car_2" route="route_dir1" depart="0.00" departLane="1" departPos="516.06" departSpeed="23.98"/>
    <vType id="Car_3" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.51" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="3" type="Car_3" route="route_dir2" depart="0.00" departLane="0" departPos="413.69" departSpeed="23.16"/>
    <vType id="Car_4" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.11" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="4" type="Car_4" route="route_dir2" depart="0.00" departLane="0" departPos="379.35" departSpeed="23.75"/>
    <vType id="Truck_5" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.73" width="2.47" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="5" type="Truck_5" route="route_dir1" depart="0.00" departLane="0" departPos="440.14" departSpeed="22.69"/>
    <vType id="Truck_6" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.14" width="2.56" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="6" type="Truck_6" route="route_dir2" depart="0.00" departLane="0" departPos="336.49" departSpeed="22.64"/>
    <vType id="Car_7" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.35" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="7" type="Car_7" route="route_dir1" depart="0.00" departLane="1" departPos="373.84" departSpeed="23.04"/>
    <vType id="Truck_8" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.90" width="2.53" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="8" type="Truck_8" route="route_dir1" depart="0.00" departLane="1" departPos="419.99" departSpeed="23.03"/>
    <vType id="Truck_9" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.45" width="2.47" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="9" type="Truck_9" route="route_dir1" depart="0.00" departLane="0" departPos="342.28" departSpeed="23.04"/>
    <vType id="Car_10" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.07" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="10" type="Car_10" route="route_dir2" depart="0.00" departLane="2" departPos="480.12" departSpeed="27.70"/>
    <vType id="Car_11" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.98" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="11" type="Car_11" route="route_dir2" depart="0.00" departLane="1" departPos="283.19" departSpeed="27.37"/>
    <vType id="Truck_12" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.77" width="2.49" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="12" type="Truck_12" route="route_dir1" depart="0.00" departLane="0" departPos="286.84" departSpeed="22.51"/>
    <vType id="Car_13" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.52" width="1.73" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="13" type="Car_13" route="route_dir1" depart="0.00" departLane="2" departPos="493.34" departSpeed="31.92"/>
    <vType id="Truck_14" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.83" width="2.50" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="14" type="Truck_14" route="route_dir2" depart="0.00" departLane="0" departPos="226.41" departSpeed="23.17"/>
    <vType id="Truck_15" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.47" width="2.56" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="15" type="Truck_15" route="route_dir1" depart="0.00" departLane="0" departPos="222.32" departSpeed="22.06"/>
    <vType id="Car_16" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.84" width="1.95" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="16" type="Car_16" route="route_dir2" depart="0.00" departLane="1" departPos="429.68" departSpeed="27.85"/>
    <vType id="Truck_17" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.10" width="2.57" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="17" type="Truck_17" route="route_dir1" depart="0.00" departLane="0" departPos="163.62" departSpeed="21.88"/>
    <vType id="Car_18" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.48" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="18" type="Car_18" route="route_dir2" depart="0.00" departLane="1" departPos="375.47" departSpeed="27.58"/>
    <vType id="Car_19" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.01" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="19" type="Car_19" route="route_dir2" depart="0.00" departLane="2" departPos="419.06" departSpeed="28.75"/>
    <vType id="Car_20" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="20" type="Car_20" route="route_dir1" depart="0.00" departLane="2" departPos="374.69" departSpeed="30.04"/>
    <vType id="Car_21" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.31" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="21" type="Car_21" route="route_dir1" depart="0.00" departLane="2" departPos="429.84" departSpeed="30.99"/>
    <vType id="Car_22" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.43" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="22" type="Car_22" route="route_dir1" depart="0.00" departLane="1" departPos="293.65" departSpeed="24.44"/>
    <vType id="Car_23" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.25" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="23" type="Car_23" route="route_dir1" depart="0.00" departLane="2" departPos="272.50" departSpeed="30.12"/>
    <vType id="Car_24" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.50" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="24" type="Car_24" route="route_dir2" depart="0.00" departLane="1" departPos="329.39" departSpeed="28.10"/>
    <vType id="Car_25" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.86" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="25" type="Car_25" route="route_dir2" depart="0.00" departLane="2" departPos="364.65" departSpeed="29.87"/>
    <vType id="Car_26" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.57" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="26" type="Car_26" route="route_dir2" depart="0.00" departLane="0" departPos="163.19" departSpeed="25.11"/>
    <vType id="Car_27" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.66" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="27" type="Car_27" route="route_dir1" depart="0.00" departLane="1" departPos="215.43" departSpeed="26.87"/>
    <vType id="Car_28" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="28" type="Car_28" route="route_dir2" depart="0.00" departLane="2" departPos="292.42" departSpeed="29.91"/>
    <vType id="Car_29" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.86" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="29" type="Car_29" route="route_dir2" depart="0.00" departLane="2" departPos="237.75" departSpeed="30.12"/>
    <vType id="Car_30" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.35" width="1.72" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="30" type="Car_30" route="route_dir1" depart="0.00" departLane="1" departPos="173.47" departSpeed="25.86"/>
    <vType id="Car_31" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.44" width="1.95" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="31" type="Car_31" route="route_dir2" depart="0.00" departLane="2" departPos="165.94" departSpeed="34.06"/>
    <vType id="Truck_32" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.86" width="2.51" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="32" type="Truck_32" route="route_dir2" depart="0.00" departLane="0" departPos="129.12" departSpeed="23.28"/>
    <vType id="Car_33" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="33" type="Car_33" route="route_dir1" depart="0.00" departLane="2" departPos="208.75" departSpeed="29.83"/>
    <vType id="Car_34" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.16" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="34" type="Car_34" route="route_dir2" depart="0.00" departLane="1" departPos="202.35" departSpeed="29.60"/>
    <vType id="Car_35" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.03" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="35" type="Car_35" route="route_dir1" depart="0.00" departLane="2" departPos="163.27" departSpeed="29.08"/>
    <vType id="Car_36" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.74" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="36" type="Car_36" route="route_dir1" depart="0.00" departLane="1" departPos="124.25" departSpeed="27.40"/>
    <vType id="Car_37" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.86" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="37" type="Car_37" route="route_dir2" depart="0.00" departLane="1" departPos="113.31" departSpeed="29.10"/>
    <vType id="Car_38" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.72" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="38" type="Car_38" route="route_dir2" depart="0.00" departLane="2" departPos="137.41" departSpeed="32.11"/>
    <vType id="Car_39" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.80" width="1.77" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="39" type="Car_39" route="route_dir1" depart="0.00" departLane="2" departPos="124.79" departSpeed="28.55"/>
    <vType id="Truck_40" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="10.62" width="2.46" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="40" type="Truck_40" route="route_dir1" depart="0.20" departLane="0" departPos="113.83" departSpeed="20.72"/>
    <vType id="Car_41" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.24" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="41" type="Car_41" route="route_dir2" depart="0.84" departLane="2" departPos="111.75" departSpeed="31.84"/>
    <vType id="Car_42" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.98" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="42" type="Car_42" route="route_dir1" depart="1.20" departLane="1" departPos="111.64" departSpeed="26.96"/>
    <vType id="Truck_43" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.98" width="2.47" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="43" type="Truck_43" route="route_dir2" depart="1.76" departLane="0" departPos="115.90" departSpeed="22.62"/>
    <vType id="Car_44" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="44" type="Car_44" route="route_dir1" depart="1.80" departLane="2" departPos="111.95" departSpeed="31.21"/>
    <vType id="Car_45" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.29" width="1.79" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="45" type="Car_45" route="route_dir2" depart="2.08" departLane="2" departPos="111.39" departSpeed="30.59"/>
    <vType id="Car_46" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.16" width="1.73" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="46" type="Car_46" route="route_dir2" depart="2.72" departLane="1" departPos="111.73" departSpeed="27.77"/>
    <vType id="Truck_47" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="10.94" width="2.51" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="47" type="Truck_47" route="route_dir1" depart="3.00" departLane="0" departPos="114.52" departSpeed="21.27"/>
    <vType id="Car_48" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.76" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="48" type="Car_48" route="route_dir2" depart="3.56" departLane="2" departPos="111.38" departSpeed="28.57"/>
    <vType id="Car_49" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.91" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="49" type="Car_49" route="route_dir1" depart="4.16" departLane="2" departPos="111.10" departSpeed="30.37"/>
    <vType id="Truck_50" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.07" width="2.53" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="50" type="Truck_50" route="route_dir2" depart="4.52" departLane="1" departPos="117.50" departSpeed="23.98"/>
    <vType id="Car_51" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.55" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="51" type="Car_51" route="route_dir1" depart="4.68" departLane="1" departPos="111.24" departSpeed="23.21"/>
    <vType id="Car_52" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.29" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="52" type="Car_52" route="route_dir2" depart="5.64" departLane="0" departPos="111.12" departSpeed="21.90"/>
    <vType id="Car_53" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.64" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="53" type="Car_53" route="route_dir1" depart="5.92" departLane="2" departPos="110.83" departSpeed="30.23"/>
    <vType id="Car_54" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="54" type="Car_54" route="route_dir2" depart="6.52" departLane="2" departPos="111.83" departSpeed="32.69"/>
    <vType id="Truck_55" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="10.99" width="2.50" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="55" type="Truck_55" route="route_dir2" depart="7.04" departLane="0" departPos="114.20" departSpeed="19.81"/>
    <vType id="Car_56" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.57" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="56" type="Car_56" route="route_dir2" depart="7.28" departLane="2" departPos="112.04" departSpeed="30.37"/>
    <vType id="Car_57" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.49" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="57" type="Car_57" route="route_dir1" depart="7.36" departLane="1" departPos="110.83" departSpeed="25.56"/>
    <vType id="Car_58" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.71" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="58" type="Car_58" route="route_dir2" depart="7.76" departLane="1" departPos="111.15" departSpeed="27.69"/>
    <vType id="Car_59" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="59" type="Car_59" route="route_dir2" depart="8.44" departLane="2" departPos="111.63" departSpeed="29.19"/>
    <vType id="Car_60" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.87" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="60" type="Car_60" route="route_dir1" depart="8.76" departLane="2" departPos="111.03" departSpeed="32.87"/>
    <vType id="Truck_61" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.30" width="2.54" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="61" type="Truck_61" route="route_dir1" depart="8.80" departLane="0" departPos="114.54" departSpeed="23.04"/>
    <vType id="Car_62" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.16" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="62" type="Car_62" route="route_dir1" depart="10.04" departLane="2" departPos="110.61" departSpeed="29.68"/>
    <vType id="Car_63" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.42" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="63" type="Car_63" route="route_dir2" depart="10.12" departLane="2" departPos="111.59" departSpeed="29.00"/>
    <vType id="Truck_64" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.23" width="2.59" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="64" type="Truck_64" route="route_dir1" depart="11.24" departLane="0" departPos="117.31" departSpeed="21.80"/>
    <vType id="Truck_65" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.89" width="2.55" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="65" type="Truck_65" route="route_dir2" depart="11.24" departLane="0" departPos="116.79" departSpeed="22.67"/>
    <vType id="Car_66" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.03" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="66" type="Car_66" route="route_dir1" depart="11.44" departLane="1" departPos="111.77" departSpeed="28.80"/>
    <vType id="Car_67" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.52" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="67" type="Car_67" route="route_dir2" depart="11.44" departLane="2" departPos="111.51" departSpeed="28.31"/>
    <vType id="Car_68" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.47" width="1.96" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="68" type="Car_68" route="route_dir2" depart="12.68" departLane="2" departPos="111.87" departSpeed="27.97"/>
    <vType id="Car_69" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.02" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="69" type="Car_69" route="route_dir1" depart="13.00" departLane="2" departPos="111.33" departSpeed="28.54"/>
    <vType id="Car_70" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.44" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="70" type="Car_70" route="route_dir2" depart="13.44" departLane="1" departPos="111.03" departSpeed="24.93"/>
    <vType id="Car_71" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.18" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="71" type="Car_71" route="route_dir1" depart="14.08" departLane="0" departPos="111.06" departSpeed="25.46"/>
    <vType id="Car_72" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.49" width="1.74" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="72" type="Car_72" route="route_dir2" depart="14.24" departLane="2" departPos="111.37" departSpeed="28.07"/>
    <vType id="Car_73" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.03" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="73" type="Car_73" route="route_dir1" depart="15.32" departLane="2" departPos="111.02" departSpeed="29.17"/>
    <vType id="Truck_74" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.64" width="2.48" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="74" type="Truck_74" route="route_dir1" depart="15.40" departLane="0" departPos="117.35" departSpeed="23.66"/>
    <vType id="Car_75" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.34" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="75" type="Car_75" route="route_dir2" depart="15.40" departLane="0" departPos="111.68" departSpeed="24.99"/>
    <vType id="Car_76" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.43" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="76" type="Car_76" route="route_dir2" depart="16.40" departLane="2" departPos="111.65" departSpeed="28.17"/>
    <vType id="Car_77" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.48" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="77" type="Car_77" route="route_dir1" depart="16.96" departLane="1" departPos="111.54" departSpeed="28.33"/>
    <vType id="Car_78" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.14" width="1.95" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="78" type="Car_78" route="route_dir2" depart="17.12" departLane="0" departPos="111.46" departSpeed="25.87"/>
    <vType id="Car_79" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.51" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="79" type="Car_79" route="route_dir1" depart="17.28" departLane="2" departPos="111.33" departSpeed="29.87"/>
    <vType id="Truck_80" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.48" width="2.53" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="80" type="Truck_80" route="route_dir1" depart="17.80" departLane="0" departPos="116.24" departSpeed="22.53"/>
    <vType id="Car_81" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.78" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="81" type="Car_81" route="route_dir1" depart="18.04" departLane="1" departPos="111.42" departSpeed="26.84"/>
    <vType id="Car_82" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.51" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="82" type="Car_82" route="route_dir2" depart="18.40" departLane="2" departPos="111.25" departSpeed="27.79"/>
    <vType id="Truck_83" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.65" width="2.58" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="83" type="Truck_83" route="route_dir2" depart="19.52" departLane="0" departPos="116.66" departSpeed="23.98"/>
    <vType id="Truck_84" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.49" width="2.56" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="84" type="Truck_84" route="route_dir1" depart="20.32" departLane="0" departPos="117.44" departSpeed="21.81"/>
    <vType id="Car_85" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.43" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="85" type="Car_85" route="route_dir1" depart="20.44" departLane="2" departPos="111.68" departSpeed="28.47"/>
    <vType id="Car_86" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.37" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="86" type="Car_86" route="route_dir2" depart="20.76" departLane="2" departPos="111.13" departSpeed="28.59"/>
    <vType id="Car_87" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.60" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="87" type="Car_87" route="route_dir1" depart="21.56" departLane="1" departPos="111.88" departSpeed="28.11"/>
    <vType id="Car_88" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="88" type="Car_88" route="route_dir2" depart="21.56" departLane="0" departPos="111.72" departSpeed="25.26"/>
    <vType id="Car_89" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="89" type="Car_89" route="route_dir2" depart="22.12" departLane="2" departPos="111.13" departSpeed="28.44"/>
    <vType id="Truck_90" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.36" width="2.57" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="90" type="Truck_90" route="route_dir1" depart="22.80" departLane="0" departPos="116.93" departSpeed="21.30"/>
    <vType id="Car_91" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.62" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="91" type="Car_91" route="route_dir1" depart="22.92" departLane="2" departPos="111.36" departSpeed="26.60"/>
    <vType id="Car_92" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.93" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="92" type="Car_92" route="route_dir2" depart="23.44" departLane="2" departPos="111.41" departSpeed="26.80"/>
    <vType id="Car_93" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.48" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="93" type="Car_93" route="route_dir2" depart="23.52" departLane="0" departPos="111.36" departSpeed="26.12"/>
    <vType id="Car_94" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.80" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="94" type="Car_94" route="route_dir1" depart="24.92" departLane="2" departPos="111.27" departSpeed="27.58"/>
    <vType id="Car_95" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.29" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="95" type="Car_95" route="route_dir2" depart="25.40" departLane="2" departPos="111.85" departSpeed="27.86"/>
    <vType id="Car_96" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.40" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="96" type="Car_96" route="route_dir2" depart="25.44" departLane="1" departPos="111.74" departSpeed="26.79"/>
    <vType id="Car_97" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.39" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="97" type="Car_97" route="route_dir1" depart="26.48" departLane="1" departPos="111.27" departSpeed="26.80"/>
    <vType id="Car_98" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.74" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="98" type="Car_98" route="route_dir1" depart="26.52" departLane="2" departPos="111.79" departSpeed="27.49"/>
    <vType id="Truck_99" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.81" width="2.51" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="99" type="Truck_99" route="route_dir2" depart="26.84" departLane="0" departPos="115.80" departSpeed="24.30"/>
    <vType id="Car_100" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.04" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="100" type="Car_100" route="route_dir1" depart="27.52" departLane="2" departPos="111.85" departSpeed="26.04"/>
    <vType id="Car_101" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.80" width="1.98" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="101" type="Car_101" route="route_dir2" depart="27.80" departLane="2" departPos="111.67" departSpeed="29.36"/>
    <vType id="Car_102" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.76" width="1.79" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="102" type="Car_102" route="route_dir1" depart="28.80" departLane="0" departPos="111.39" departSpeed="26.63"/>
    <vType id="Car_103" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.75" width="1.99" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="103" type="Car_103" route="route_dir2" depart="29.04" departLane="1" departPos="111.29" departSpeed="29.23"/>
    <vType id="Truck_104" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.47" width="2.47" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="104" type="Truck_104" route="route_dir2" depart="29.04" departLane="0" departPos="117.43" departSpeed="22.34"/>
    <vType id="Car_105" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.53" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="105" type="Car_105" route="route_dir1" depart="29.08" departLane="2" departPos="111.73" departSpeed="26.87"/>
    <vType id="Car_106" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.03" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="106" type="Car_106" route="route_dir1" depart="30.40" departLane="1" departPos="111.85" departSpeed="24.93"/>
    <vType id="Car_107" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.33" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="107" type="Car_107" route="route_dir2" depart="30.84" departLane="2" departPos="111.40" departSpeed="30.08"/>
    <vType id="Car_108" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.30" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="108" type="Car_108" route="route_dir1" depart="31.92" departLane="2" departPos="110.86" departSpeed="30.78"/>
    <vType id="Truck_109" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.97" width="2.51" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="109" type="Truck_109" route="route_dir2" depart="32.00" departLane="0" departPos="117.99" departSpeed="22.13"/>
    <vType id="Car_110" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.28" width="1.96" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="110" type="Car_110" route="route_dir2" depart="32.08" departLane="1" departPos="111.86" departSpeed="27.34"/>
    <vType id="Truck_111" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.06" width="2.55" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="111" type="Truck_111" route="route_dir1" depart="32.36" departLane="0" departPos="117.21" departSpeed="22.68"/>
    <vType id="Car_112" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.52" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="112" type="Car_112" route="route_dir1" depart="33.36" departLane="2" departPos="111.08" departSpeed="29.31"/>
    <vType id="Car_113" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.52" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="113" type="Car_113" route="route_dir2" depart="33.96" departLane="2" departPos="111.71" departSpeed="33.97"/>
    <vType id="Car_114" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.37" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="114" type="Car_114" route="route_dir1" depart="34.04" departLane="1" departPos="111.35" departSpeed="23.83"/>
    <vType id="Car_115" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.80" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="115" type="Car_115" route="route_dir2" depart="34.24" departLane="1" departPos="110.81" departSpeed="26.27"/>
    <vType id="Car_116" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.33" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="116" type="Car_116" route="route_dir2" depart="34.96" departLane="2" departPos="111.81" departSpeed="30.60"/>
    <vType id="Car_117" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.01" width="1.97" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="117" type="Car_117" route="route_dir1" depart="35.24" departLane="2" departPos="111.01" departSpeed="29.22"/>
    <vType id="Car_118" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.61" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="118" type="Car_118" route="route_dir2" depart="36.36" departLane="0" departPos="111.04" departSpeed="24.08"/>
    <vType id="Truck_119" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.83" width="2.52" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="119" type="Truck_119" route="route_dir1" depart="36.40" departLane="0" departPos="115.20" departSpeed="22.12"/>
    <vType id="Car_120" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.20" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="120" type="Car_120" route="route_dir2" depart="37.12" departLane="1" departPos="111.68" departSpeed="28.22"/>
    <vType id="Car_121" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.59" width="1.79" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="121" type="Car_121" route="route_dir2" depart="37.24" departLane="2" departPos="111.38" departSpeed="31.60"/>
    <vType id="Car_122" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.68" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="122" type="Car_122" route="route_dir1" depart="37.60" departLane="2" departPos="111.29" departSpeed="29.81"/>
    <vType id="Car_123" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.78" width="1.80" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="123" type="Car_123" route="route_dir2" depart="38.24" departLane="2" departPos="111.96" departSpeed="30.39"/>
    <vType id="Car_124" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.65" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="124" type="Car_124" route="route_dir2" depart="38.44" departLane="0" departPos="111.63" departSpeed="23.02"/>
    <vType id="Car_125" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.97" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="125" type="Car_125" route="route_dir1" depart="38.76" departLane="2" departPos="111.55" departSpeed="27.97"/>
    <vType id="Car_126" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.65" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="126" type="Car_126" route="route_dir1" depart="39.00" departLane="1" departPos="110.95" departSpeed="27.96"/>
    <vType id="Car_127" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.84" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="127" type="Car_127" route="route_dir2" depart="39.28" departLane="1" departPos="111.72" departSpeed="28.05"/>
    <vType id="Car_128" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.75" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="128" type="Car_128" route="route_dir1" depart="40.12" departLane="0" departPos="111.41" departSpeed="24.92"/>
    <vType id="Car_129" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.53" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="129" type="Car_129" route="route_dir2" depart="40.32" departLane="2" departPos="111.16" departSpeed="28.30"/>
    <vType id="Car_130" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.51" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="130" type="Car_130" route="route_dir1" depart="41.08" departLane="2" departPos="110.81" departSpeed="30.87"/>
    <vType id="Truck_131" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.98" width="2.49" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="131" type="Truck_131" route="route_dir2" depart="41.20" departLane="0" departPos="115.17" departSpeed="22.45"/>
    <vType id="Truck_132" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.64" width="2.46" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="132" type="Truck_132" route="route_dir1" depart="42.00" departLane="0" departPos="117.09" departSpeed="22.21"/>
    <vType id="Car_133" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.18" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="133" type="Car_133" route="route_dir2" depart="42.28" departLane="2" departPos="111.03" departSpeed="30.02"/>
    <vType id="Car_134" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.74" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="134" type="Car_134" route="route_dir1" depart="42.60" departLane="1" departPos="111.56" departSpeed="29.50"/>
    <vType id="Car_135" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.91" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="135" type="Car_135" route="route_dir1" depart="43.24" departLane="2" departPos="111.29" departSpeed="31.21"/>
    <vType id="Car_136" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.10" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="136" type="Car_136" route="route_dir1" depart="43.92" departLane="1" departPos="111.75" departSpeed="26.12"/>
    <vType id="Truck_137" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.59" width="2.46" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="137" type="Truck_137" route="route_dir1" depart="44.68" departLane="0" departPos="117.65" departSpeed="21.97"/>
    <vType id="Car_138" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.43" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="138" type="Car_138" route="route_dir2" depart="44.80" departLane="1" departPos="111.84" departSpeed="30.00"/>
    <vType id="Car_139" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.22" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="139" type="Car_139" route="route_dir2" depart="45.12" departLane="2" departPos="110.85" departSpeed="32.92"/>
    <vType id="Car_140" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.05" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="140" type="Car_140" route="route_dir1" depart="45.16" departLane="2" departPos="112.05" departSpeed="32.72"/>
    <vType id="Car_141" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.53" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="141" type="Car_141" route="route_dir1" depart="46.20" departLane="2" departPos="110.90" departSpeed="28.29"/>
    <vType id="Car_142" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.57" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="142" type="Car_142" route="route_dir2" depart="46.32" departLane="2" departPos="111.67" departSpeed="30.46"/>
    <vType id="Car_143" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.23" width="1.71" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="143" type="Car_143" route="route_dir1" depart="47.04" departLane="0" departPos="110.71" departSpeed="23.67"/>
    <vType id="Car_144" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.24" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="144" type="Car_144" route="route_dir2" depart="47.20" departLane="2" departPos="111.39" departSpeed="28.45"/>
    <vType id="Car_145" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.52" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="145" type="Car_145" route="route_dir1" depart="47.20" departLane="1" departPos="111.71" departSpeed="25.75"/>
    <vType id="Truck_146" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.65" width="2.49" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="146" type="Truck_146" route="route_dir2" depart="48.04" departLane="0" departPos="114.79" departSpeed="24.23"/>
    <vType id="Car_147" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.38" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="147" type="Car_147" route="route_dir2" depart="48.40" departLane="1" departPos="111.52" departSpeed="27.06"/>
    <vType id="Car_148" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.18" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="148" type="Car_148" route="route_dir1" depart="48.72" departLane="1" departPos="111.04" departSpeed="24.83"/>
    <vType id="Car_149" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.69" width="1.99" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="149" type="Car_149" route="route_dir1" depart="49.52" departLane="2" departPos="111.84" departSpeed="28.82"/>
    <vType id="Car_150" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.11" width="1.98" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="150" type="Car_150" route="route_dir2" depart="49.88" departLane="2" departPos="111.39" departSpeed="31.45"/>
    <vType id="Truck_151" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.38" width="2.49" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="151" type="Truck_151" route="route_dir1" depart="50.32" departLane="0" departPos="116.80" departSpeed="22.68"/>
    <vType id="Car_152" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.12" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="152" type="Car_152" route="route_dir2" depart="50.36" departLane="1" departPos="112.14" departSpeed="25.93"/>
    <vType id="Car_153" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.03" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="153" type="Car_153" route="route_dir1" depart="51.16" departLane="1" departPos="110.98" departSpeed="25.94"/>
    <vType id="Car_154" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.67" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="154" type="Car_154" route="route_dir2" depart="51.52" departLane="2" departPos="111.78" departSpeed="30.81"/>
    <vType id="Truck_155" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.78" width="2.57" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="155" type="Truck_155" route="route_dir2" depart="51.92" departLane="0" departPos="115.78" departSpeed="22.63"/>
    <vType id="Car_156" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.66" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="156" type="Car_156" route="route_dir1" depart="51.92" departLane="2" departPos="110.84" departSpeed="28.86"/>
    <vType id="Truck_157" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.24" width="2.48" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="157" type="Truck_157" route="route_dir1" depart="53.12" departLane="1" departPos="116.89" departSpeed="23.99"/>
    <vType id="Car_158" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.49" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="158" type="Car_158" route="route_dir2" depart="54.04" departLane="2" departPos="111.84" departSpeed="33.14"/>
    <vType id="Car_159" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.65" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="159" type="Car_159" route="route_dir1" depart="54.04" departLane="0" departPos="111.39" departSpeed="21.98"/>
    <vType id="Car_160" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.59" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="160" type="Car_160" route="route_dir1" depart="54.48" departLane="2" departPos="110.83" departSpeed="31.84"/>
    <vType id="Car_161" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.40" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="161" type="Car_161" route="route_dir2" depart="54.64" departLane="1" departPos="111.30" departSpeed="29.17"/>
    <vType id="Car_162" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.58" width="1.79" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="162" type="Car_162" route="route_dir2" depart="55.08" departLane="2" departPos="111.50" departSpeed="29.95"/>
    <vType id="Car_163" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="163" type="Car_163" route="route_dir1" depart="55.32" departLane="2" departPos="111.23" departSpeed="29.73"/>
    <vType id="Truck_164" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.34" width="2.50" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="164" type="Truck_164" route="route_dir1" depart="55.52" departLane="0" departPos="116.92" departSpeed="20.36"/>
    <vType id="Car_165" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.98" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="165" type="Car_165" route="route_dir1" depart="55.56" departLane="1" departPos="111.48" departSpeed="26.60"/>
    <vType id="Car_166" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.87" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="166" type="Car_166" route="route_dir2" depart="56.60" departLane="2" departPos="112.19" departSpeed="29.42"/>
    <vType id="Truck_167" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.86" width="2.58" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="167" type="Truck_167" route="route_dir2" depart="56.64" departLane="0" departPos="117.58" departSpeed="23.13"/>
    <vType id="Car_168" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="168" type="Car_168" route="route_dir1" depart="57.76" departLane="1" departPos="111.59" departSpeed="25.16"/>
    <vType id="Car_169" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.60" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="169" type="Car_169" route="route_dir2" depart="58.36" departLane="2" departPos="112.03" departSpeed="28.63"/>
    <vType id="Car_170" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.92" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="170" type="Car_170" route="route_dir1" depart="58.40" departLane="2" departPos="111.83" departSpeed="31.64"/>
    <vType id="Truck_171" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.66" width="2.54" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="171" type="Truck_171" route="route_dir2" depart="59.28" departLane="0" departPos="117.27" departSpeed="21.84"/>
    <vType id="Car_172" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.27" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="172" type="Car_172" route="route_dir1" depart="59.52" departLane="1" departPos="111.11" departSpeed="25.80"/>
    <vType id="Car_173" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.73" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="173" type="Car_173" route="route_dir2" depart="60.32" departLane="2" departPos="111.56" departSpeed="28.57"/>
    <vType id="Car_174" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.78" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="174" type="Car_174" route="route_dir1" depart="61.16" departLane="1" departPos="111.85" departSpeed="25.50"/>
    <vType id="Car_175" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="175" type="Car_175" route="route_dir2" depart="61.92" departLane="2" departPos="111.08" departSpeed="27.83"/>
    <vType id="Car_176" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.80" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="176" type="Car_176" route="route_dir1" depart="62.40" departLane="2" departPos="111.02" departSpeed="31.72"/>
    <vType id="Car_177" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.77" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="177" type="Car_177" route="route_dir1" depart="62.72" departLane="0" departPos="111.68" departSpeed="23.37"/>
    <vType id="Car_178" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.29" width="1.80" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="178" type="Car_178" route="route_dir2" depart="63.68" departLane="1" departPos="111.24" departSpeed="28.81"/>
    <vType id="Car_179" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.96" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="179" type="Car_179" route="route_dir1" depart="63.76" departLane="1" departPos="111.08" departSpeed="27.70"/>
    <vType id="Car_180" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.96" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="180" type="Car_180" route="route_dir1" depart="63.76" departLane="2" departPos="111.63" departSpeed="30.03"/>
    <vType id="Car_181" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.57" width="1.70" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="181" type="Car_181" route="route_dir2" depart="64.56" departLane="2" departPos="111.08" departSpeed="30.95"/>
    <vType id="Truck_182" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.63" width="2.54" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="182" type="Truck_182" route="route_dir1" depart="64.80" departLane="0" departPos="114.58" departSpeed="22.19"/>
    <vType id="Car_183" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.54" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="183" type="Car_183" route="route_dir2" depart="64.96" departLane="1" departPos="111.44" departSpeed="27.23"/>
    <vType id="Car_184" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="184" type="Car_184" route="route_dir1" depart="65.04" departLane="1" departPos="111.28" departSpeed="25.09"/>
    <vType id="Car_185" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.42" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="185" type="Car_185" route="route_dir1" depart="65.96" departLane="2" departPos="111.86" departSpeed="30.17"/>
    <vType id="Car_186" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.22" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="186" type="Car_186" route="route_dir2" depart="66.28" departLane="1" departPos="111.81" departSpeed="26.78"/>
    <vType id="Car_187" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.36" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="187" type="Car_187" route="route_dir2" depart="66.56" departLane="2" departPos="111.68" departSpeed="33.00"/>
    <vType id="Car_188" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.09" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="188" type="Car_188" route="route_dir2" depart="67.44" departLane="2" departPos="111.45" departSpeed="30.02"/>
    <vType id="Car_189" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.90" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="189" type="Car_189" route="route_dir1" depart="67.72" departLane="1" departPos="111.79" departSpeed="26.02"/>
    <vType id="Truck_190" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.94" width="2.51" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="190" type="Truck_190" route="route_dir2" depart="67.72" departLane="0" departPos="117.36" departSpeed="23.82"/>
    <vType id="Car_191" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.85" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="191" type="Car_191" route="route_dir1" depart="67.88" departLane="2" departPos="111.97" departSpeed="28.62"/>
    <vType id="Car_192" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.73" width="1.72" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="192" type="Car_192" route="route_dir2" depart="68.56" departLane="1" departPos="112.00" departSpeed="29.23"/>
    <vType id="Car_193" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.28" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="193" type="Car_193" route="route_dir2" depart="69.24" departLane="2" departPos="111.99" departSpeed="30.97"/>
    <vType id="Truck_194" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.47" width="2.46" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="194" type="Truck_194" route="route_dir1" depart="69.52" departLane="0" departPos="117.20" departSpeed="22.21"/>
    <vType id="Car_195" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.32" width="1.80" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="195" type="Car_195" route="route_dir2" depart="69.72" departLane="1" departPos="111.29" departSpeed="28.00"/>
    <vType id="Car_196" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.46" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="196" type="Car_196" route="route_dir1" depart="70.00" departLane="2" departPos="111.64" departSpeed="28.66"/>
    <vType id="Car_197" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.45" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="197" type="Car_197" route="route_dir2" depart="70.28" departLane="2" departPos="111.02" departSpeed="28.84"/>
    <vType id="Truck_198" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.05" width="2.60" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="198" type="Truck_198" route="route_dir2" depart="70.32" departLane="0" departPos="114.51" departSpeed="22.21"/>
    <vType id="Car_199" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.94" width="1.79" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="199" type="Car_199" route="route_dir1" depart="71.76" departLane="2" departPos="111.95" departSpeed="28.37"/>
    <vType id="Truck_200" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.72" width="2.56" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="200" type="Truck_200" route="route_dir1" depart="72.12" departLane="0" departPos="114.45" departSpeed="20.82"/>
    <vType id="Car_201" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.50" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="201" type="Car_201" route="route_dir2" depart="72.24" departLane="1" departPos="111.92" departSpeed="27.08"/>
    <vType id="Car_202" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.56" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="202" type="Car_202" route="route_dir2" depart="72.52" departLane="2" departPos="111.26" departSpeed="29.73"/>
    <vType id="Car_203" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.95" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="203" type="Car_203" route="route_dir2" depart="73.60" departLane="1" departPos="110.79" departSpeed="26.06"/>
    <vType id="Car_204" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.23" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="204" type="Car_204" route="route_dir1" depart="73.96" departLane="2" departPos="111.42" departSpeed="28.96"/>
    <vType id="Car_205" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.00" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="205" type="Car_205" route="route_dir1" depart="74.28" departLane="1" departPos="110.58" departSpeed="25.14"/>
    <vType id="Car_206" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.59" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="206" type="Car_206" route="route_dir2" depart="74.40" departLane="2" departPos="111.36" departSpeed="29.66"/>
    <vType id="Truck_207" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.83" width="2.53" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="207" type="Truck_207" route="route_dir2" depart="75.36" departLane="0" departPos="115.33" departSpeed="23.32"/>
    <vType id="Car_208" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.04" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="208" type="Car_208" route="route_dir1" depart="75.44" departLane="2" departPos="111.73" departSpeed="28.85"/>
    <vType id="Car_209" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.02" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="209" type="Car_209" route="route_dir1" depart="75.80" departLane="1" departPos="111.65" departSpeed="24.70"/>
    <vType id="Car_210" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.25" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="210" type="Car_210" route="route_dir1" depart="76.68" departLane="2" departPos="111.09" departSpeed="28.67"/>
    <vType id="Car_211" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.76" width="1.73" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="211" type="Car_211" route="route_dir2" depart="76.76" departLane="2" departPos="111.20" departSpeed="31.16"/>
    <vType id="Car_212" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.71" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="212" type="Car_212" route="route_dir2" depart="77.56" departLane="1" departPos="111.17" departSpeed="26.47"/>
    <vType id="Car_213" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.76" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="213" type="Car_213" route="route_dir2" depart="77.84" departLane="2" departPos="111.81" departSpeed="30.30"/>
    <vType id="Truck_214" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.72" width="2.56" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="214" type="Truck_214" route="route_dir1" depart="77.92" departLane="0" departPos="117.33" departSpeed="23.57"/>
    <vType id="Car_215" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.30" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="215" type="Car_215" route="route_dir1" depart="78.24" departLane="2" departPos="111.04" departSpeed="28.42"/>
    <vType id="Car_216" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.38" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="216" type="Car_216" route="route_dir1" depart="78.56" departLane="1" departPos="110.71" departSpeed="28.08"/>
    <vType id="Car_217" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.70" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="217" type="Car_217" route="route_dir2" depart="79.44" departLane="0" departPos="111.38" departSpeed="24.91"/>
    <vType id="Car_218" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.00" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="218" type="Car_218" route="route_dir2" depart="79.52" departLane="2" departPos="111.00" departSpeed="29.89"/>
    <vType id="Car_219" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.13" width="1.98" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="219" type="Car_219" route="route_dir1" depart="79.64" departLane="1" departPos="111.72" departSpeed="25.75"/>
    <vType id="Car_220" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="220" type="Car_220" route="route_dir1" depart="79.96" departLane="2" departPos="111.33" departSpeed="27.95"/>
    <vType id="Truck_221" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.10" width="2.57" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="221" type="Truck_221" route="route_dir1" depart="80.32" departLane="0" departPos="117.13" departSpeed="22.74"/>
    <vType id="Car_222" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.52" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="222" type="Car_222" route="route_dir2" depart="80.88" departLane="1" departPos="111.04" departSpeed="28.98"/>
    <vType id="Car_223" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.99" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="223" type="Car_223" route="route_dir2" depart="81.16" departLane="2" departPos="112.18" departSpeed="29.97"/>
    <vType id="Car_224" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.67" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="224" type="Car_224" route="route_dir1" depart="82.36" departLane="2" departPos="111.75" departSpeed="28.81"/>
    <vType id="Truck_225" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="11.64" width="2.50" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="225" type="Truck_225" route="route_dir1" depart="82.88" departLane="0" departPos="114.48" departSpeed="21.68"/>
    <vType id="Car_226" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.47" width="1.95" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="226" type="Car_226" route="route_dir2" depart="82.96" departLane="2" departPos="111.04" departSpeed="29.91"/>
    <vType id="Car_227" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.74" width="1.74" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="227" type="Car_227" route="route_dir1" depart="83.68" departLane="1" departPos="111.04" departSpeed="26.10"/>
    <vType id="Car_228" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.91" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="228" type="Car_228" route="route_dir1" depart="84.52" departLane="2" departPos="111.61" departSpeed="30.91"/>
    <vType id="Car_229" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.59" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="229" type="Car_229" route="route_dir2" depart="84.80" departLane="2" departPos="111.94" departSpeed="29.37"/>
    <vType id="Truck_230" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.51" width="2.50" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="230" type="Truck_230" route="route_dir1" depart="85.60" departLane="1" departPos="117.51" departSpeed="22.58"/>
    <vType id="Truck_231" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.04" width="2.58" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="231" type="Truck_231" route="route_dir1" depart="85.84" departLane="0" departPos="117.76" departSpeed="21.98"/>
    <vType id="Car_232" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.01" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="232" type="Car_232" route="route_dir2" depart="86.00" departLane="1" departPos="111.67" departSpeed="28.50"/>
    <vType id="Car_233" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.61" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="233" type="Car_233" route="route_dir2" depart="86.76" departLane="0" departPos="111.99" departSpeed="27.03"/>
    <vType id="Car_234" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="234" type="Car_234" route="route_dir1" depart="86.84" departLane="2" departPos="111.95" departSpeed="31.78"/>
    <vType id="Car_235" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.72" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="235" type="Car_235" route="route_dir2" depart="87.28" departLane="2" departPos="111.47" departSpeed="31.53"/>
    <vType id="Car_236" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.86" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="236" type="Car_236" route="route_dir2" depart="88.28" departLane="1" departPos="112.00" departSpeed="29.73"/>
    <vType id="Truck_237" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.93" width="2.50" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="237" type="Truck_237" route="route_dir2" depart="88.76" departLane="0" departPos="117.81" departSpeed="23.93"/>
    <vType id="Car_238" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.80" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="238" type="Car_238" route="route_dir1" depart="88.84" departLane="1" departPos="110.93" departSpeed="25.80"/>
    <vType id="Truck_239" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.31" width="2.46" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="239" type="Truck_239" route="route_dir1" depart="89.00" departLane="0" departPos="116.92" departSpeed="22.21"/>
    <vType id="Car_240" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.75" width="1.96" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="240" type="Car_240" route="route_dir2" depart="89.20" departLane="2" departPos="111.13" departSpeed="32.38"/>
    <vType id="Car_241" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.41" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="241" type="Car_241" route="route_dir1" depart="89.80" departLane="2" departPos="111.61" departSpeed="35.01"/>
    <vType id="Car_242" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.55" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="242" type="Car_242" route="route_dir2" depart="90.00" departLane="1" departPos="111.89" departSpeed="28.06"/>
    <vType id="Car_243" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.54" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="243" type="Car_243" route="route_dir1" depart="90.72" departLane="1" departPos="110.80" departSpeed="25.06"/>
    <vType id="Car_244" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.34" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="244" type="Car_244" route="route_dir2" depart="90.72" departLane="2" departPos="111.92" departSpeed="30.44"/>
    <vType id="Car_245" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.66" width="1.77" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="245" type="Car_245" route="route_dir1" depart="91.00" departLane="2" departPos="110.88" departSpeed="31.98"/>
    <vType id="Car_246" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.20" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="246" type="Car_246" route="route_dir2" depart="91.16" departLane="0" departPos="111.48" departSpeed="23.39"/>
    <vType id="Truck_247" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.70" width="2.54" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="247" type="Truck_247" route="route_dir1" depart="91.60" departLane="0" departPos="117.19" departSpeed="22.25"/>
    <vType id="Car_248" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.02" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="248" type="Car_248" route="route_dir2" depart="91.76" departLane="2" departPos="111.36" departSpeed="28.07"/>
    <vType id="Car_249" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.94" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="249" type="Car_249" route="route_dir1" depart="92.60" departLane="2" departPos="110.96" departSpeed="27.66"/>
    <vType id="Car_250" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.74" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="250" type="Car_250" route="route_dir2" depart="93.56" departLane="2" departPos="111.65" departSpeed="27.96"/>
    <vType id="Car_251" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.01" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="251" type="Car_251" route="route_dir2" depart="93.80" departLane="0" departPos="111.83" departSpeed="24.67"/>
    <vType id="Truck_252" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.82" width="2.52" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="252" type="Truck_252" route="route_dir1" depart="93.96" departLane="0" departPos="117.70" departSpeed="21.54"/>
    <vType id="Car_253" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.52" width="1.71" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="253" type="Car_253" route="route_dir1" depart="94.84" departLane="2" departPos="111.19" departSpeed="27.12"/>
    <vType id="Car_254" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.67" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="254" type="Car_254" route="route_dir2" depart="95.48" departLane="2" departPos="112.01" departSpeed="28.29"/>
    <vType id="Car_255" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.38" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="255" type="Car_255" route="route_dir2" depart="96.04" departLane="0" departPos="111.17" departSpeed="24.84"/>
    <vType id="Car_256" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.87" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="256" type="Car_256" route="route_dir2" depart="96.32" departLane="1" departPos="111.27" departSpeed="26.43"/>
    <vType id="Truck_257" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="15.84" width="2.51" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="257" type="Truck_257" route="route_dir1" depart="96.64" departLane="0" departPos="116.70" departSpeed="21.22"/>
    <vType id="Truck_258" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.32" width="2.47" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="258" type="Truck_258" route="route_dir2" depart="97.40" departLane="0" departPos="117.22" departSpeed="22.90"/>
    <vType id="Car_259" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.30" width="1.83" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="259" type="Car_259" route="route_dir1" depart="97.48" departLane="2" departPos="110.93" departSpeed="30.03"/>
    <vType id="Car_260" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.86" width="1.72" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="260" type="Car_260" route="route_dir2" depart="97.96" departLane="2" departPos="111.69" departSpeed="27.32"/>
    <vType id="Car_261" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.83" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="261" type="Car_261" route="route_dir1" depart="98.96" departLane="1" departPos="111.66" departSpeed="29.72"/>
    <vType id="Car_262" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.05" width="1.85" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="262" type="Car_262" route="route_dir1" depart="99.08" departLane="0" departPos="111.88" departSpeed="22.93"/>
    <vType id="Car_263" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.20" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="263" type="Car_263" route="route_dir1" depart="99.56" departLane="2" departPos="110.91" departSpeed="30.37"/>
    <vType id="Car_264" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.81" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="264" type="Car_264" route="route_dir1" depart="99.96" departLane="1" departPos="111.11" departSpeed="26.99"/>
    <vType id="Truck_265" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.73" width="2.46" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="265" type="Truck_265" route="route_dir2" depart="100.20" departLane="0" departPos="115.05" departSpeed="22.95"/>
    <vType id="Car_266" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.36" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="266" type="Car_266" route="route_dir1" depart="100.36" departLane="0" departPos="111.17" departSpeed="23.04"/>
    <vType id="Car_267" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.61" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="267" type="Car_267" route="route_dir1" depart="100.48" departLane="2" departPos="111.45" departSpeed="28.03"/>
    <vType id="Car_268" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.18" width="1.75" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="268" type="Car_268" route="route_dir2" depart="101.24" departLane="2" departPos="111.49" departSpeed="32.55"/>
    <vType id="Truck_269" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.06" width="2.49" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="269" type="Truck_269" route="route_dir1" depart="102.00" departLane="0" departPos="116.79" departSpeed="21.12"/>
    <vType id="Car_270" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.08" width="1.73" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="270" type="Car_270" route="route_dir1" depart="102.28" departLane="1" departPos="111.48" departSpeed="26.34"/>
    <vType id="Car_271" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.01" width="1.74" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="271" type="Car_271" route="route_dir2" depart="102.28" departLane="1" departPos="111.49" departSpeed="28.86"/>
    <vType id="Car_272" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.47" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="272" type="Car_272" route="route_dir2" depart="102.80" departLane="2" departPos="112.08" departSpeed="30.85"/>
    <vType id="Car_273" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.71" width="1.95" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="273" type="Car_273" route="route_dir1" depart="103.52" departLane="2" departPos="111.93" departSpeed="31.09"/>
    <vType id="Truck_274" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.67" width="2.49" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="274" type="Truck_274" route="route_dir2" depart="103.88" departLane="0" departPos="115.71" departSpeed="23.60"/>
    <vType id="Car_275" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.67" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="275" type="Car_275" route="route_dir1" depart="104.44" departLane="2" departPos="111.46" departSpeed="29.99"/>
    <vType id="Car_276" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.87" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="276" type="Car_276" route="route_dir1" depart="104.60" departLane="1" departPos="111.92" departSpeed="26.82"/>
    <vType id="Car_277" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.84" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="277" type="Car_277" route="route_dir2" depart="104.64" departLane="2" departPos="111.23" departSpeed="31.71"/>
    <vType id="Truck_278" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="12.50" width="2.56" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="278" type="Truck_278" route="route_dir1" depart="104.68" departLane="0" departPos="115.38" departSpeed="21.43"/>
    <vType id="Car_279" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.22" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="279" type="Car_279" route="route_dir2" depart="104.68" departLane="1" departPos="111.07" departSpeed="30.84"/>
    <vType id="Car_280" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.67" width="1.76" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="280" type="Car_280" route="route_dir2" depart="105.48" departLane="2" departPos="111.22" departSpeed="29.68"/>
    <vType id="Car_281" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.80" width="1.94" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="281" type="Car_281" route="route_dir2" depart="105.80" departLane="0" departPos="111.64" departSpeed="22.95"/>
    <vType id="Car_282" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.08" width="1.70" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="282" type="Car_282" route="route_dir1" depart="106.28" departLane="2" departPos="112.16" departSpeed="30.52"/>
    <vType id="Car_283" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.54" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="283" type="Car_283" route="route_dir2" depart="106.32" departLane="1" departPos="112.00" departSpeed="29.62"/>
    <vType id="Car_284" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.06" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="284" type="Car_284" route="route_dir1" depart="106.68" departLane="1" departPos="111.61" departSpeed="29.32"/>
    <vType id="Car_285" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.87" width="1.84" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="285" type="Car_285" route="route_dir2" depart="107.20" departLane="1" departPos="111.74" departSpeed="27.36"/>
    <vType id="Truck_286" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="16.16" width="2.46" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="286" type="Truck_286" route="route_dir1" depart="107.36" departLane="0" departPos="117.26" departSpeed="21.16"/>
    <vType id="Car_287" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.58" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="287" type="Car_287" route="route_dir2" depart="107.72" departLane="2" departPos="112.21" departSpeed="32.15"/>
    <vType id="Car_288" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.88" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="288" type="Car_288" route="route_dir1" depart="107.80" departLane="2" departPos="111.05" departSpeed="28.29"/>
    <vType id="Car_289" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.60" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="289" type="Car_289" route="route_dir1" depart="108.12" departLane="1" departPos="111.52" departSpeed="26.86"/>
    <vType id="Truck_290" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.46" width="2.51" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="290" type="Truck_290" route="route_dir2" depart="108.48" departLane="0" departPos="117.97" departSpeed="21.87"/>
    <vType id="Car_291" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.78" width="1.78" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="291" type="Car_291" route="route_dir2" depart="108.60" departLane="2" departPos="111.85" departSpeed="30.48"/>
    <vType id="Car_292" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.80" width="1.77" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="292" type="Car_292" route="route_dir1" depart="109.60" departLane="1" departPos="110.40" departSpeed="22.08"/>
    <vType id="Car_293" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.09" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="293" type="Car_293" route="route_dir1" depart="109.64" departLane="2" departPos="111.59" departSpeed="27.41"/>
    <vType id="Car_294" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.54" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="294" type="Car_294" route="route_dir2" depart="110.12" departLane="2" departPos="111.36" departSpeed="29.53"/>
    <vType id="Car_295" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.15" width="1.87" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="295" type="Car_295" route="route_dir2" depart="110.88" departLane="1" departPos="110.86" departSpeed="29.43"/>
    <vType id="Truck_296" vClass="truck" guiShape="truck" color="0.6,0.6,0.7" length="17.80" width="2.50" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="296" type="Truck_296" route="route_dir2" depart="111.48" departLane="0" departPos="118.23" departSpeed="21.05"/>
    <vType id="Car_297" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.31" width="1.77" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="297" type="Car_297" route="route_dir1" depart="111.52" departLane="1" departPos="111.41" departSpeed="22.09"/>
    <vType id="Car_298" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.04" width="1.89" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="298" type="Car_298" route="route_dir2" depart="112.40" departLane="1" departPos="111.65" departSpeed="28.17"/>
    <vType id="Car_299" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.32" width="1.81" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="299" type="Car_299" route="route_dir1" depart="112.64" departLane="2" departPos="111.39" departSpeed="31.50"/>
    <vType id="Car_300" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.75" width="1.82" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="300" type="Car_300" route="route_dir1" depart="113.56" departLane="2" departPos="111.67" departSpeed="29.21"/>
    <vType id="Car_301" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.39" width="1.79" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="301" type="Car_301" route="route_dir1" depart="114.04" departLane="1" departPos="111.12" departSpeed="24.43"/>
    <vType id="Car_302" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.57" width="1.95" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="302" type="Car_302" route="route_dir2" depart="114.08" departLane="1" departPos="111.29" departSpeed="26.31"/>
    <vType id="Car_303" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.55" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="303" type="Car_303" route="route_dir2" depart="114.12" departLane="0" departPos="111.86" departSpeed="23.49"/>
    <vType id="Car_304" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.62" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="304" type="Car_304" route="route_dir1" depart="114.96" departLane="0" departPos="111.58" departSpeed="24.37"/>
    <vType id="Car_305" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.54" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="305" type="Car_305" route="route_dir2" depart="115.44" departLane="2" departPos="112.08" departSpeed="31.57"/>
    <vType id="Car_306" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.87" width="1.91" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="306" type="Car_306" route="route_dir1" depart="115.72" departLane="2" departPos="111.52" departSpeed="29.58"/>
    <vType id="Car_307" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.15" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="307" type="Car_307" route="route_dir2" depart="115.96" departLane="1" departPos="111.87" departSpeed="25.93"/>
    <vType id="Car_308" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.19" width="1.88" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="308" type="Car_308" route="route_dir1" depart="116.04" departLane="1" departPos="111.70" departSpeed="25.55"/>
    <vType id="Car_309" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="3.80" width="1.74" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="309" type="Car_309" route="route_dir1" depart="116.64" departLane="0" departPos="110.83" departSpeed="23.38"/>
    <vType id="Car_310" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.29" width="1.99" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="310" type="Car_310" route="route_dir2" depart="116.96" departLane="2" departPos="111.90" departSpeed="31.92"/>
    <vType id="Car_311" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.66" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="311" type="Car_311" route="route_dir1" depart="117.56" departLane="2" departPos="111.59" departSpeed="29.82"/>
    <vType id="Car_312" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.54" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="312" type="Car_312" route="route_dir2" depart="117.80" departLane="0" departPos="111.62" departSpeed="25.25"/>
    <vType id="Car_313" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="5.03" width="1.93" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="313" type="Car_313" route="route_dir1" depart="118.08" departLane="1" departPos="111.41" departSpeed="27.24"/>
    <vType id="Car_314" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.80" width="2.00" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="314" type="Car_314" route="route_dir1" depart="118.68" departLane="0" departPos="111.03" departSpeed="23.73"/>
    <vType id="Car_315" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.13" width="1.73" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="315" type="Car_315" route="route_dir1" depart="118.84" departLane="2" departPos="110.55" departSpeed="28.56"/>
    <vType id="Car_316" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.63" width="1.92" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="316" type="Car_316" route="route_dir2" depart="118.88" departLane="1" departPos="111.37" departSpeed="29.55"/>
    <vType id="Car_317" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.62" width="1.90" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="317" type="Car_317" route="route_dir2" depart="118.88" departLane="2" departPos="112.19" departSpeed="31.08"/>
    <vType id="Car_318" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.36" width="1.71" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="318" type="Car_318" route="route_dir1" depart="119.08" departLane="1" departPos="110.71" departSpeed="25.47"/>
    <vType id="Car_319" vClass="passenger" guiShape="passenger" color="0.9,0.8,0.2" length="4.93" width="1.86" maxSpeed="70.0" minGap="0.5" speedFactor="1"/>
    <vehicle id="319" type="Car_319" route="route_dir2" depart="119.92" departLane="0" departPos="111.85" departSpeed="25.87"/>
</routes>
