// OpenFlight writer and reader through OpenSceneGraph (the only translation unit with OSG).
#include <owt/error.hpp>
#include <owt/openflight.hpp>
#include <owt/output.hpp>

#include <osg/Geode>
#include <osg/Geometry>
#include <osg/Group>
#include <osg/Image>
#include <osg/NodeVisitor>
#include <osg/ProxyNode>
#include <osg/Texture2D>
#include <osg/TriangleFunctor>
#include <osgDB/ReadFile>
#include <osgDB/Registry>
#include <osgDB/WriteFile>

#include <filesystem>
#include <map>
#include <mutex>
#include <set>

namespace owt {

namespace fs = std::filesystem;

namespace {

// OSG's plug-in registry and the OpenFlight plug-in are not documented as thread safe.
std::mutex& osg_mutex() {
  static std::mutex m;
  return m;
}

osg::ref_ptr<osgDB::Options> flt_options(const std::string& dir, bool strip) {
  osg::ref_ptr<osgDB::Options> o = new osgDB::Options;
  // The exporter writes its records to temporary files first: keep them beside the output.
  o->setOptionString((strip ? "stripTextureFilePath tempDir=" : "tempDir=") + dir);
  return o;
}

// A texture of the model being written and where it lies.
struct TextureFile {
  osg::ref_ptr<osg::Image> image;
  fs::path path;
};

// Writes `root` as OpenFlight at `flt` (caller holds osg_mutex). The exporter also writes an
// OpenFlight texture attribute file "<texture>.attr" for each texture unless osgDB finds one
// under the name the palette stores, looking in the working directory too. The palette must
// store the bare file name (the folder can move), which alone would put the .attr file into the
// working directory. So a first pass names each texture by a unique full path beside it (its
// .attr lands there and is renamed to "<texture>.attr"), and the second pass (bare names) finds
// those files through the data file path list and writes none.
bool write_flt(osg::Node& root, const std::string& flt, const std::string& dir, const std::vector<TextureFile>& textures) {
  if (!textures.empty()) {
    const std::string tag = fs::path(flt).filename().string() + ".";
    for (const TextureFile& t : textures) t.image->setFileName((t.path.parent_path() / (tag + t.path.filename().string())).string());
    const std::string pass1 = flt + ".attr-pass.flt";
    const bool ok = osgDB::writeNodeFile(root, pass1, flt_options(dir, false).get());
    std::error_code ec;
    fs::remove(pass1, ec);
    for (const TextureFile& t : textures) {
      const fs::path written = t.image->getFileName() + ".attr";
      if (fs::exists(written, ec)) fs::rename(written, t.path.string() + ".attr", ec);
      t.image->setFileName(t.path.string());
    }
    if (!ok) return false;
  }
  osgDB::FilePathList& paths = osgDB::Registry::instance()->getDataFilePathList();
  const osgDB::FilePathList saved = paths;
  paths.push_front(dir);
  const bool ok = osgDB::writeNodeFile(root, flt, flt_options(dir, true).get());
  paths = saved;
  return ok;
}

}  // namespace

void write_openflight(const std::string& path, const TriangleSoup& soup) {
  const fs::path dir = fs::path(path).parent_path();
  osg::ref_ptr<osg::Geode> geode = new osg::Geode;
  geode->setName(fs::path(path).stem().string());
  // Faces grouped by material (one Geometry each); -1 last.
  const int nm = int(soup.materials.size());
  std::vector<std::vector<std::size_t>> groups(std::size_t(nm) + 1);
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    const int m = soup.material_of(f);
    groups[std::size_t(m >= 0 && m < nm ? m : nm)].push_back(f);
  }
  std::vector<TextureFile> textures;
  for (int g = 0; g <= nm; ++g) {
    if (groups[std::size_t(g)].empty()) continue;
    osg::ref_ptr<osg::Geometry> geom = new osg::Geometry;
    osg::ref_ptr<osg::Vec3Array> v = new osg::Vec3Array;
    osg::ref_ptr<osg::Vec3Array> n = new osg::Vec3Array;
    osg::ref_ptr<osg::Vec2Array> t = new osg::Vec2Array;
    for (std::size_t f : groups[std::size_t(g)]) {
      const Vec3 nrm = normalized(triangle_area_vector(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2)));
      for (int k = 0; k < 3; ++k) {
        const Vec3 p = soup.corner(f, k);
        v->push_back(osg::Vec3(float(p.x), float(p.y), float(p.z)));
        n->push_back(osg::Vec3(float(nrm.x), float(nrm.y), float(nrm.z)));
        if (soup.has_uvs()) t->push_back(osg::Vec2(soup.corner_uvs[3 * f + k].u, soup.corner_uvs[3 * f + k].v));
      }
    }
    geom->setVertexArray(v);
    geom->setNormalArray(n, osg::Array::BIND_PER_VERTEX);
    osg::ref_ptr<osg::Vec4Array> colour = new osg::Vec4Array;
    std::array<float, 3> kd{0.7f, 0.7f, 0.7f};
    if (g < nm) kd = soup.materials[std::size_t(g)].diffuse;
    colour->push_back(osg::Vec4(kd[0], kd[1], kd[2], 1.f));
    geom->setColorArray(colour, osg::Array::BIND_OVERALL);
    if (soup.has_uvs()) geom->setTexCoordArray(0, t, osg::Array::BIND_PER_VERTEX);
    geom->addPrimitiveSet(new osg::DrawArrays(GL_TRIANGLES, 0, GLsizei(v->size())));
    if (g < nm && soup.has_uvs() && !soup.materials[std::size_t(g)].texture_path.empty()) {
      const Material& mat = soup.materials[std::size_t(g)];
      const fs::path src(mat.texture_path);
      const fs::path dst = dir / src.filename();
      std::error_code ec;
      if (!fs::exists(dst, ec) || !fs::equivalent(src, dst, ec)) {
        if (!fs::exists(src, ec)) throw InputError(mat.texture_path, "texture not found");
        write_atomically(dst.string(), [&](const std::string& tmp) { fs::copy_file(src, tmp, fs::copy_options::overwrite_existing); });
      }
      osg::ref_ptr<osg::Image> image;
      {
        std::lock_guard<std::mutex> lock(osg_mutex());
        image = osgDB::readImageFile(dst.string());
      }
      if (!image) throw InputError(dst.string(), "OSG cannot read the texture");
      image->setFileName(dst.string());  // the palette keeps the file name only
      osg::ref_ptr<osg::Texture2D> tex = new osg::Texture2D(image);
      tex->setWrap(osg::Texture::WRAP_S, osg::Texture::CLAMP_TO_EDGE);
      tex->setWrap(osg::Texture::WRAP_T, osg::Texture::CLAMP_TO_EDGE);
      geom->getOrCreateStateSet()->setTextureAttributeAndModes(0, tex, osg::StateAttribute::ON);
      textures.push_back({image, dst});
    }
    geode->addDrawable(geom);
  }
  osg::ref_ptr<osg::Group> root = new osg::Group;
  root->setName(geode->getName());
  root->addChild(geode);
  write_atomically(path, [&](const std::string& tmp) {
    // The plug-in is chosen by extension: write to <tmp>.flt, then move onto tmp.
    const std::string flt = tmp + ".flt";
    bool ok;
    {
      std::lock_guard<std::mutex> lock(osg_mutex());
      ok = write_flt(*root, flt, dir.string(), textures);
    }
    if (!ok) {
      std::error_code ec;
      fs::remove(flt, ec);
      throw std::runtime_error(path + ": OSG could not write OpenFlight");
    }
    fs::rename(flt, tmp);
  });
}

void write_openflight_site(const std::string& path, const std::vector<std::string>& files) {
  const fs::path dir = fs::path(path).parent_path();
  osg::ref_ptr<osg::Group> root = new osg::Group;
  root->setName("site");
  for (const std::string& f : files) {
    osg::ref_ptr<osg::ProxyNode> proxy = new osg::ProxyNode;
    proxy->setFileName(0, f);
    proxy->setLoadingExternalReferenceMode(osg::ProxyNode::DEFER_LOADING_TO_DATABASE_PAGER);
    root->addChild(proxy);
  }
  write_atomically(path, [&](const std::string& tmp) {
    const std::string flt = tmp + ".flt";
    bool ok;
    {
      std::lock_guard<std::mutex> lock(osg_mutex());
      ok = write_flt(*root, flt, dir.string(), {});
    }
    if (!ok) {
      std::error_code ec;
      fs::remove(flt, ec);
      throw std::runtime_error(path + ": OSG could not write OpenFlight");
    }
    fs::rename(flt, tmp);
  });
}

namespace {

struct CountVisitor : osg::NodeVisitor {
  OpenFlightCounts counts;
  CountVisitor() : osg::NodeVisitor(TRAVERSE_ALL_CHILDREN) {}
  void apply(osg::ProxyNode& p) override {
    counts.external_refs += p.getNumFileNames();
    traverse(p);
  }
  void apply(osg::Node& node) override {
    if (node.getStateSet()) add_textures(*node.getStateSet());
    traverse(node);
  }
  void apply(osg::Drawable& d) override {
    if (d.getStateSet()) add_textures(*d.getStateSet());
    osg::Geometry* g = d.asGeometry();
    if (!g) return;
    for (unsigned i = 0; i < g->getNumPrimitiveSets(); ++i) {
      const osg::PrimitiveSet* ps = g->getPrimitiveSet(i);
      counts.vertices += ps->getNumIndices();
      counts.polygons += ps->getNumPrimitives();
    }
  }
  void add_textures(const osg::StateSet& ss) {
    for (unsigned u = 0; u < ss.getTextureAttributeList().size(); ++u) {
      const auto* tex = dynamic_cast<const osg::Texture2D*>(ss.getTextureAttribute(u, osg::StateAttribute::TEXTURE));
      if (tex && tex->getImage()) counts.textures.push_back(fs::path(tex->getImage()->getFileName()).filename().string());
    }
  }
};

}  // namespace

OpenFlightCounts read_openflight_counts(const std::string& path) {
  osg::ref_ptr<osg::Node> node;
  {
    std::lock_guard<std::mutex> lock(osg_mutex());
    node = osgDB::readNodeFile(path);
  }
  if (!node) throw InputError(path, "OSG cannot read this OpenFlight file");
  CountVisitor v;
  node->accept(v);
  return v.counts;
}

}  // namespace owt
