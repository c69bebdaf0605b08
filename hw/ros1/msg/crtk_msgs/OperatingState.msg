# crtk_msgs/OperatingState, from collaborative-robotics/crtk_msgs (MIT License,
# Copyright (c) 2019-2021 Johns Hopkins University, University of Washington,
# Worcester Polytechnic Institute; full notice in LICENSE beside this file).
# Comments do not enter the md5 sum; the fields must stay exactly as upstream.
# state: DISABLED, ENABLED, PAUSED or FAULT
std_msgs/Header header
string state
bool is_homed
bool is_busy
