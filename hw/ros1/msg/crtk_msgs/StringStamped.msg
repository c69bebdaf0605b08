# crtk_msgs/StringStamped, from collaborative-robotics/crtk_msgs (MIT License,
# Copyright (c) 2019-2021 Johns Hopkins University, University of Washington,
# Worcester Polytechnic Institute; full notice in LICENSE beside this file).
std_msgs/Header header
string string
