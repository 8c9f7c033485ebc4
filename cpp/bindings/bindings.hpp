#pragma once
// One binding function per area of the library (module.cpp calls them all),
// and the helpers several binding files share.

#include <pybind11/pybind11.h>

#include <cstddef>
#include <functional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace offroad::python {

namespace py = pybind11;

void bind_info(py::module_& m);
void bind_route(py::module_& m);
void bind_replan(py::module_& m);
void bind_local_path(py::module_& m);
void bind_surface(py::module_& m);
void bind_simulation(py::module_& m);
void bind_join(py::module_& m);
void bind_tiled(py::module_& m);

// A Python value for a message: its repr, cut short when long (an int of
// 10**400 has 401 digits; one of 10**5000 has no repr under Python's limit on
// int-to-str conversion).
inline std::string repr_of(py::handle v) {
  std::string s;
  try {
    s = py::repr(v).cast<std::string>();
  } catch (const py::error_already_set&) {
    return "a " + py::str(py::type::handle_of(v).attr("__name__")).cast<std::string>() + " without a printable value";
  }
  if (s.size() > 120) s = s.substr(0, 60) + "... (" + std::to_string(s.size()) + " characters)";
  return s;
}

/// True for Python's bool and NumPy's (numpy.bool_, named "bool" since NumPy 2).
inline bool is_bool(py::handle v) {
  if (py::isinstance<py::bool_>(v)) return true;
  const auto name = py::str(py::type::of(v).attr("__name__")).cast<std::string>();
  return name == "bool" || name == "bool_";
}

// ---- parameter structs ---------------------------------------------------------------------------

/// What a field takes, for the TypeError of a value of another type.
template <class V>
const char* expected_type() {
  if constexpr (std::is_same_v<V, bool>) return "True or False";
  else if constexpr (std::is_integral_v<V>) return "an integer";
  else if constexpr (std::is_floating_point_v<V>) return "a number";
  else if constexpr (std::is_enum_v<V>) return "a member of the enum";
  else return "a list of the field's items";
}

/// Whether offroad has a validate(const T&).
template <class T, class = void>
struct has_validate : std::false_type {};
template <class T>
struct has_validate<T, std::void_t<decltype(validate(std::declval<const T&>()))>> : std::true_type {};

/// The fields of a bound parameter struct T: name, setter from Python (TypeError naming
/// T.field and the value for a value of another type) and getter.
template <class T>
struct StructField {
  std::string name;
  const char* expected;
  std::function<void(T&, py::handle)> set;  // throws py::cast_error for a value of another type
  std::function<py::object(const T&)> get;

  static std::vector<StructField>& all() {
    static std::vector<StructField> fields;  // filled once, when the module is imported
    return fields;
  }
};

/// `base` with the fields given in order (`args`) and by name (`kwargs`) set: a TypeError names an
/// unknown field (and lists the fields) or a value of another type. No value is checked here:
/// that is validate()'s.
template <class T>
T with_fields(T base, const char* owner, const py::args& args, const py::kwargs& kwargs) {
  auto& fields = StructField<T>::all();
  const auto set = [&](const StructField<T>& f, py::handle v) {
    try {
      f.set(base, v);
    } catch (const py::cast_error&) {
      throw py::type_error(std::string(owner) + "." + f.name + " = " + repr_of(v) + ": expected " + f.expected);
    }
  };
  if (args.size() > fields.size())
    throw py::type_error(std::string(owner) + "() takes at most " + std::to_string(fields.size()) +
                         " positional arguments, got " + std::to_string(args.size()));
  std::vector<bool> given(fields.size(), false);
  for (std::size_t k = 0; k < args.size(); ++k) set(fields[k], args[k]), given[k] = true;
  for (const auto& [key, value] : kwargs) {
    const auto name = py::str(key).cast<std::string>();
    std::size_t k = 0;
    while (k < fields.size() && fields[k].name != name) ++k;
    if (k == fields.size()) {
      std::string known;
      for (const auto& f : fields) known += (known.empty() ? "" : ", ") + f.name;
      throw py::type_error(std::string(owner) + " has no field '" + name + "' (fields: " + known + ")");
    }
    if (given[k]) throw py::type_error(std::string(owner) + "() got " + name + " twice");
    set(fields[k], value), given[k] = true;
  }
  return base;
}

/// A C++ parameter struct as a Python class, the way ruckig binds its InputParameter: the fields
/// read-write (def_readwrite), a constructor taking any of them in order or by name (the others
/// keep the C++ defaults; only the types are checked, with pybind11's conversions but True or False
/// alone for a flag), validate() (the C++ validate(const T&), the one check:
/// ValueError "T.field = value: expected rule") and a repr showing every field.
template <class T>
class StructBinding {
 public:
  StructBinding(py::module_& m, const char* name, const char* doc) : cls_(m, name, doc) {
    const std::string owner = name;
    cls_.def(py::init([owner](const py::args& args, const py::kwargs& kwargs) {
               return with_fields(T{}, owner.c_str(), args, kwargs);
             }),
             ("The fields in order or by name; those not given keep their defaults. Nothing is checked: call "
              "validate(). " + owner + "(**fields)").c_str());
    if constexpr (has_validate<T>::value)
      cls_.def(
          "validate", [](const T& t) { validate(t); },
          ("The C++ check of the fields (offroad::validate(const " + owner + "&)): ValueError \"" + owner +
           ".field = value: expected rule\" for the first bad one.").c_str());
    cls_.def("__repr__", [owner](const T& t) {
      std::string s = owner + "(";
      const auto& fields = StructField<T>::all();
      for (std::size_t k = 0; k < fields.size(); ++k)
        s += (k ? ", " : "") + fields[k].name + "=" + py::repr(fields[k].get(t)).template cast<std::string>();
      return s + ")";
    });
  }

  template <class V>
  StructBinding& field(const char* name, V T::*member, const char* doc) {
    cls_.def_readwrite(name, member, doc);
    StructField<T>::all().push_back({name, expected_type<V>(),
                                     [member](T& t, py::handle v) {
                                       // a number for a flag is a mistake: True or False only
                                       if constexpr (std::is_same_v<V, bool>)
                                         if (!is_bool(v)) throw py::cast_error();
                                       t.*member = v.cast<V>();
                                     },
                                     [member](const T& t) { return py::cast(t.*member); }});
    return *this;
  }

  /// A field Python sees converted: get(const T&) -> a Python object, set(T&, py::handle) (throws
  /// py::cast_error for a value it cannot take).
  template <class Get, class Set>
  StructBinding& property(const char* name, const char* expected, Get get, Set set, const char* doc) {
    cls_.def_property(
        name, [get](const T& t) -> py::object { return get(t); },
        [set, name = std::string(name), expected](T& t, const py::object& v) {
          try {
            set(t, v);
          } catch (const py::cast_error&) {
            throw py::type_error(name + " = " + repr_of(v) + ": expected " + expected);
          }
        },
        doc);
    StructField<T>::all().push_back({name, expected, [set](T& t, py::handle v) { set(t, v); },
                                     [get](const T& t) -> py::object { return get(t); }});
    return *this;
  }

 private:
  py::class_<T> cls_;
};

}  // namespace offroad::python
