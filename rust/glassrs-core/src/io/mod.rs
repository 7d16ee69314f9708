//! Reading and writing sensor data: packet captures (pcap / pcapng), live UDP, and the sensors'
//! packet formats.

pub mod pcap;
pub mod sensors;
pub mod udp;
