// Rewrites a .vdb file with OpenVDB itself, choosing what Python's bindings cannot: the file's
// compression flags. Used by tools/make_vdb_fixtures.py so Kiri's reader is tested on files
// OpenVDB wrote with each codec.
//
//   vdb_rewrite IN OUT FLAGS
//
// FLAGS is OpenVDB's io::COMPRESS_* bit set: 0 none, 1 zip, 2 active mask, 4 blosc.
#include <openvdb/openvdb.h>

#include <cstdlib>
#include <iostream>

int main(int argc, char** argv)
{
    if (argc != 4) {
        std::cerr << "usage: vdb_rewrite IN OUT FLAGS\n";
        return 2;
    }
    openvdb::initialize();
    openvdb::io::File in(argv[1]);
    in.open();
    openvdb::GridPtrVecPtr grids = in.getGrids();
    openvdb::MetaMap::Ptr meta = in.getMetadata();
    in.close();
    openvdb::io::File out(argv[2]);
    out.setCompression(static_cast<uint32_t>(std::atoi(argv[3])));
    out.write(*grids, *meta);
    out.close();
    return 0;
}
